#pragma once
// What every front end that steps a swarm in lock step shares (maf train, maf eval, maf.ParallelEnv): the
// experiment made ready for it, and the reward of each tick.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maf/communicator.hpp"
#include "swarm/reward.hpp"

namespace maf::swarm {

/// How an experiment document is changed for a lock-step run.
struct session_settings {
    /// Every agent that has a controller gets this one (`{"class_name": ..., "params": ...}`); none: as written.
    std::optional<nlohmann::json> controller;
    bool needs_field = false;  ///< that controller decides on fields, so the drones build them
    double duration_s = 30;
    std::uint64_t seed = 0;
    unsigned threads = 1;
    bool records = false;  ///< keep the log handlers, else drop them (and the fields nobody records)
    double jitter_m = 0;   ///< drones starting at a point start up to this far from it (seeded)
};

/// The experiment `doc` ready for a lock-step run: one MemoryCommunicator, Thread workers, the virtual
/// clock, the duration and seed of the settings, and the controller of the settings. Throws config_error.
[[nodiscard]] nlohmann::json prepare_experiment(nlohmann::json doc, const session_settings& s);

/// The rewards of the drones named `ids`, tick after tick (docs/learning.md, "Reward"), in the world's
/// dimensions: a world with heights (3D) counts them, a 2D world does not.
class reward_tracker {
public:
    explicit reward_tracker(reward_weights w) : weights_(w) {}
    /// After a tick: each drone's reward and whether it is outside, in the order of `ids`; none on the
    /// first tick (no earlier positions). Drones not in the channel yet count as not moved.
    [[nodiscard]] std::optional<step_rewards> update(communicator& comm, const std::vector<std::string>& ids);
    /// The same from the drones' positions after the tick (the world is read from `comm`); none before the
    /// first positions.
    [[nodiscard]] std::optional<step_rewards> update(std::vector<vec3> positions, communicator& comm);
    /// The last positions, in the order of `ids` of the last update.
    [[nodiscard]] const std::vector<vec3>& positions() const noexcept { return last_; }
    /// The world at the last update: the arena, the points of interest, and whether heights count.
    [[nodiscard]] const reward_world& world() const noexcept { return world_; }

private:
    reward_weights weights_;
    std::vector<vec3> last_;
    reward_world world_;
    bool started_ = false;
};

}  // namespace maf::swarm
