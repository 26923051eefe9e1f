#pragma once
// The learning reward of the field-modulation swarm (docs/learning.md): one number per drone and step,
// computed from the swarm's state, shared by `maf train`, `maf eval` and the Python environment.

#include <cstddef>
#include <span>
#include <vector>

#include "maf/config.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

/// The reward's terms and weights. The defaults express the paper's three hypotheses: approach the points
/// of interest, keep clear of neighbours, stay inside the arena.
struct reward_weights {
    double progress = 10;       ///< per metre the drone moved toward its nearest point of interest
    double distance = 1;        ///< per metre between the drone and its nearest point of interest (a cost)
    double crowding = 1;        ///< cost of a step with a neighbour closer than `min_distance`
    double min_distance = 0.3;  ///< metres
    double outside = 10;        ///< cost of a step outside the arena's limits
};

/// `reward` of a config (every key optional; weights >= 0, min_distance > 0).
[[nodiscard]] reward_weights read_reward_weights(config_reader& config);

/// One drone's step as the reward sees it.
struct drone_step {
    vec3 before;  ///< where the drone was before the step
    vec3 after;   ///< where it is after
};

/// Where the rewards are earned. In a 2D world (`spatial` false) heights do not count: distances are in x, y
/// and the arena has no floor or ceiling. In a 3D world (a FieldModulationEnvironment with heights) distances
/// are in space and a drone below `z_min` or above `z_max` is outside.
struct reward_world {
    box arena;
    std::vector<vec3> points;  ///< the points of interest
    bool spatial = false;
};

/// What one step earned each drone, and whether it ended outside the arena.
struct step_rewards {
    std::vector<double> reward;
    std::vector<bool> outside;
};

/// The rewards of one step of the swarm: `drones[i]` moved from `before` to `after`; `world` is as it is after
/// the step. Neighbours are the other drones' `after`. O(N) with a spatial index for the neighbours (and, in 2D,
/// for the points of interest; in 3D they are searched one by one, being few). A swarm without points of
/// interest gets no progress or distance terms.
[[nodiscard]] step_rewards reward_step(std::span<const drone_step> drones, const reward_world& world,
                                       const reward_weights& w);

}  // namespace maf::swarm
