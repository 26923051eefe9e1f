#pragma once
// What `maf train` and `maf eval` share: experiments made ready for learning, and the reward of each tick.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "learning/model.hpp"
#include "maf/communicator.hpp"
#include "swarm/reward.hpp"

namespace maf::learning {

using nlohmann::json;

/// How an experiment document is changed for a lock-step learning run.
struct session_settings {
    std::optional<std::filesystem::path> model;  ///< drones flown by DQNController with this model; none: as written
    input_spec input;
    double duration_s = 30;
    std::uint64_t seed = 0;
    unsigned threads = 1;
    bool records = false;  ///< keep the log handlers (eval), else drop them (training)
    double jitter_m = 0;   ///< drones starting at a point start up to this far from it (seeded)
    double epsilon = 0;    ///< the DQN drones' exploration
};

/// The experiment `doc` ready for a lock-step run: one MemoryCommunicator, Thread workers, the virtual
/// clock, the duration and seed of the settings; with a model, every agent that has a controller gets a
/// DQNController (a `pooled` input lets the drones skip building the field). Throws config_error.
[[nodiscard]] json prepare_experiment(json doc, const session_settings& s);

/// The rewards of the drones named `ids`, tick after tick (docs/learning.md, "Reward").
class reward_tracker {
public:
    explicit reward_tracker(swarm::reward_weights w) : weights_(w) {}
    /// After a tick: each drone's reward and whether it is outside, in the order of `ids`; none on the
    /// first tick (no earlier positions). Drones not in the channel yet count as not moved.
    [[nodiscard]] std::optional<swarm::step_rewards> update(communicator& comm, const std::vector<std::string>& ids);
    /// The last positions, in the order of `ids` of the last update.
    [[nodiscard]] const std::vector<swarm::vec2>& positions() const noexcept { return last_; }

private:
    swarm::reward_weights weights_;
    std::vector<swarm::vec2> last_;
    bool started_ = false;
};

}  // namespace maf::learning
