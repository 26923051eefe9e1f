#pragma once
// What the training methods share (maf train): the training file's common keys, the log, and the Double DQN step
// that the benchmarks time too.

#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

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

/// The `dqn` section of a training file, and the episodes'.
struct dqn_settings {
    std::filesystem::path experiment;
    json experiment_doc;
    swarm::reward_weights reward;
    double episode_s = 30;
    double jitter_m = 0;
    unsigned episodes = 100;
    double max_minutes = 0;  // 0: no limit
    double gamma = 0.95;
    double learning_rate = 1e-3;
    std::size_t batch_size = 64;
    std::size_t replay = 50000;
    std::size_t warmup = 1000;
    unsigned train_every = 1;
    unsigned target_update = 500;
    double epsilon_start = 1.0;
    double epsilon_end = 0.05;
    double epsilon_steps = 20000;
    double huber_delta = 1.0;
    double grad_clip = 10;
    unsigned eval_every = 10;
    unsigned checkpoint_every = 50;
    std::optional<std::filesystem::path> init;
};

/// One Double DQN step on a sampled batch: the online network picks the next action, the target network
/// values it; Huber loss, gradients clipped by norm, one optimiser step. Returns the loss.
[[nodiscard]] double ddqn_update(q_model::impl& online, q_model::impl& target, torch::optim::Optimizer& optimiser,
                                 const replay_buffer::sample& b, const dqn_settings& s);

/// `"method": "dqn"`: online Double DQN on lock-step episodes of the experiment (dqn.cpp).
[[nodiscard]] json train_dqn(config_reader& top, common_settings& c, const train_options& o, registry& reg);

/// `"method": "imitation"`: behaviour cloning of recorded runs' fields and actions (imitation.cpp).
[[nodiscard]] json train_imitation(config_reader& top, common_settings& c, const train_options& o);

}  // namespace maf::learning
