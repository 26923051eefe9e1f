#pragma once
// `maf train` and `maf eval`: the learning loop of the paper around DQNController (docs/learning.md).

#include <atomic>
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "learning/model.hpp"
#include "maf/registry.hpp"

namespace maf::learning {

struct train_options {
    std::filesystem::path out;  ///< where the models, train.csv and the curve go; default: next to the file
    unsigned threads = 1;       ///< the simulation's pool and libtorch's threads; results repeat per count
    bool progress = true;       ///< a line per episode (or epoch) on stderr
    /// Set by the SIGINT/SIGTERM handler: the episode (or epoch) under way finishes, then the models, the curve
    /// and the summary (`"finished": false`) are written. None: training runs to its end.
    const std::atomic<int>* signal = nullptr;
};

/// Trains as the training file says (`method`: "dqn" or "imitation"; docs/learning.md) and returns a
/// summary, also written to OUT/summary.json. Throws config_error for a wrong file (exit 2).
[[nodiscard]] nlohmann::json train(const std::filesystem::path& training_file, const train_options& options,
                                   registry& reg);

/// An example training file, for `maf train --help`.
inline constexpr std::string_view example_training_file = R"({
  "experiment": "circle_around_center.json",
  "method": "dqn",
  "input": "pooled",
  "network": {"type": "mlp", "hidden": [64, 64]},
  "seed": 1,
  "reward": {"progress": 10, "distance": 1, "crowding": 1, "min_distance": 0.3, "outside": 10},
  "episode": {"duration": 30, "jitter": 0.2},
  "dqn": {"episodes": 200, "max_minutes": 10, "gamma": 0.95, "learning_rate": 0.001,
          "batch_size": 64, "replay": 50000, "warmup": 1000, "target_update": 500,
          "epsilon": {"start": 1.0, "end": 0.05, "steps": 20000}, "eval_every": 10}
}
(For behaviour cloning: "method": "imitation", "imitation": {"runs": ["runs/.../<run>"], "epochs": 20}.
 For continuous actions: "method": "td3", "td3": {"episodes": 60, "max_speed": 0.5, "noise": {"start": 0.5}}.))";

struct eval_options {
    std::filesystem::path out;  ///< run directories of both sides
    double duration_s = 150;
    unsigned threads = 1;
    std::string input = "pooled";
    int frames = 1;
    double epsilon = 0;      ///< the model's exploration: a Q-network's epsilon (1: a random policy), an actor's noise
    double max_speed = 0.5;  ///< an actor's ActorController max_speed (m/s)
    nlohmann::json reward;   ///< the reward's weights (docs/learning.md); empty: the defaults
};

/// `maf eval MODEL EXPERIMENT`: the experiment as written and with its drones flown by `model`, each under
/// the virtual clock, recorded, with `maf metrics`' figures and the mean reward side by side.
[[nodiscard]] nlohmann::json evaluate(const std::filesystem::path& model, const std::filesystem::path& experiment,
                                      const eval_options& options, registry& reg);

/// `maf bench dqn`, the networks' part: DQN updates per second (batch 64) and greedy inference per
/// agent-step batched over 1, 100 and 1,000 drones, for the default `pooled` and `field` networks; TD3's updates
/// and actor inference on the pooled input, 2D and 3D.
[[nodiscard]] nlohmann::json bench_networks(unsigned threads);

/// Writes a freshly initialised default network of `head` for `input` (benchmarks, tests).
void write_random_model(const std::filesystem::path& file, const input_spec& input, std::uint64_t seed,
                        model_head head);

}  // namespace maf::learning
