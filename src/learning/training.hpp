#pragma once
// What the training methods share (maf train): the training file's common keys, the log, and the Double DQN step
// that the benchmarks time too.

#include <torch/nn/functional/loss.h>
#include <torch/nn/utils/clip_grad.h>
#include <torch/optim/adam.h>
#include <torch/utils.h>  // set_num_threads

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "learning/model.hpp"
#include "learning/train.hpp"
#include "maf/config.hpp"
#include "maf/errors.hpp"
#include "maf/record_file.hpp"
#include "network.hpp"
#include "replay_buffer.hpp"
#include "session.hpp"

namespace maf::learning {

/// The keys every training file shares.
struct common_settings {
    std::filesystem::path base;  ///< the training file's folder: relative paths start here
    input_spec input;
    bool dimensions_given = false;  ///< the file says `dimensions`; else the method finds them (settle_dimensions)
    json network;
    std::uint64_t seed = 1;
};

/// `p` from a training file: relative to the file's folder unless absolute.
inline std::filesystem::path resolve(const std::filesystem::path& base, const std::string& p) {
    const std::filesystem::path path(p);
    return path.is_absolute() ? path : base / path;
}

/// The network's dimensions are those of the drones it learns from (`found`, in `where`): the file's
/// `dimensions` must agree when it gives them.
inline void settle_dimensions(common_settings& c, int found, std::string_view where) {
    if (c.dimensions_given && c.input.dimensions != found) {
        throw config_error("dimensions",
                           fmt::format("the file says {}, and {} are {}D", c.input.dimensions, where, found));
    }
    c.input.dimensions = found;
}

/// `loss`, or throws when it is not finite: the network diverged (a learning rate too high) or the inputs hold
/// NaN, and going on would only write NaN weights that `maf eval` then flies.
inline double finite_loss(const torch::Tensor& loss, std::string_view where) {
    const double value = loss.item<double>();
    if (!std::isfinite(value)) {
        throw std::runtime_error(fmt::format(
            "the training loss is {} at {}: the network diverged (try a lower learning_rate) or the inputs hold NaN; "
            "the models written before it are kept",
            value, where));
    }
    return value;
}

/// The text of the signal that asked the training to stop (SIGINT, SIGTERM), once one has; empty until then.
inline std::string stop_request(const train_options& o) {
    const int sig = o.signal != nullptr ? o.signal->load() : 0;
    return sig != 0 ? signal_text(sig) : std::string();
}

/// A CSV file written row by row and flushed, so that a stopped training keeps what it did.
class csv_log {
public:
    csv_log(const std::filesystem::path& file, const std::string& header) : out_(file) { row(header); }
    void row(const std::string& line) { out_.append(line + '\n'); }

private:
    record_file out_;
};

/// TD3's own keys (docs/continuous-actions.md), in the `td3` section.
struct td3_settings {
    double actor_learning_rate = 1e-3;
    double tau = 0.005;         ///< the targets' soft update
    unsigned policy_delay = 2;  ///< critic updates per actor update
    double target_noise = 0.2;  ///< the smoothing noise on the target action
    double noise_clip = 0.5;    ///< ... clipped to this
    double max_speed = 0.5;     ///< m/s of an actor output 1 (ActorController's max_speed)
    std::vector<int> critic_hidden{64, 64};
};

/// The section of an online training file (`dqn` or `td3`), and the episodes'.
struct online_settings {
    std::filesystem::path experiment;
    json experiment_doc;
    swarm::reward_weights reward;
    double episode_s = 30;
    double jitter_m = 0;
    unsigned episodes = 100;
    double max_minutes = 0;  // 0: no limit
    double gamma = 0.95;
    double learning_rate = 1e-3;  // the Q-network's, or TD3's critics'
    std::size_t batch_size = 64;
    std::size_t replay = 50000;
    std::size_t warmup = 1000;
    unsigned train_every = 1;
    unsigned target_update = 500;
    // The exploration's schedule: DQN's epsilon, TD3's noise deviation.
    double exploration_start = 1.0;
    double exploration_end = 0.05;
    double exploration_steps = 20000;
    double huber_delta = 1.0;
    double grad_clip = 10;
    unsigned eval_every = 10;
    unsigned checkpoint_every = 50;
    std::optional<std::filesystem::path> init;
    td3_settings td3;
};

/// What an online training method does to its networks; the episodes around it are the same for all
/// (online.cpp).
class learner {
public:
    virtual ~learner() = default;
    /// The network the drones fly, trained in place.
    [[nodiscard]] virtual std::shared_ptr<q_model> policy() = 0;
    /// One update on a sampled batch; returns its loss.
    [[nodiscard]] virtual double update(const replay_buffer::sample& b) = 0;
};

/// One Double DQN step on a sampled batch: the online network picks the next action, the target network
/// values it; Huber loss, gradients clipped by norm, one optimiser step. Returns the loss.
[[nodiscard]] double ddqn_update(q_model::impl& online, q_model::impl& target, torch::optim::Optimizer& optimiser,
                                 const replay_buffer::sample& b, const online_settings& s);

/// Moves `target`'s parameters toward `online`'s: target = (1 - tau) target + tau online (tau 1: a copy).
void soft_update(torch::jit::Module& target, const torch::jit::Module& online, double tau);

/// The network training starts from: `s.init`, or a new one of `head`. A missing or unusable `init` is a
/// mistake in the training file (exit 2), as a wrong model of a DQNController is in an experiment.
[[nodiscard]] q_model initial_model(const online_settings& s, const common_settings& c, model_head head,
                                    std::string_view section);

/// Double DQN (dqn.cpp).
[[nodiscard]] std::unique_ptr<learner> make_dqn_learner(const online_settings& s, const common_settings& c);
/// TD3, twin critics and a delayed actor (td3.cpp).
[[nodiscard]] std::unique_ptr<learner> make_td3_learner(const online_settings& s, const common_settings& c);

/// `"method": "dqn"` or `"td3"`: online learning on lock-step episodes of the experiment (online.cpp).
[[nodiscard]] json train_online(config_reader& top, common_settings& c, const train_options& o, registry& reg,
                                model_head head);

/// `"method": "imitation"`: behaviour cloning of recorded runs' fields and actions (imitation.cpp).
[[nodiscard]] json train_imitation(config_reader& top, common_settings& c, const train_options& o);

}  // namespace maf::learning
