#pragma once
// How a drone turns its controller's actions into the velocity it flies (docs/continuous-actions.md): an action of
// its table at max_vel, a continuous action (a velocity) with its speed clamped to max_vel, and with max_accel the
// change of velocity in a step limited. VirtualDrone2D/3D and CFDrone2D/3D fly by it.

#include <string_view>

#include "maf/config.hpp"
#include "maf/swarm/action.hpp"
#include "maf/swarm/controller.hpp"

namespace maf::swarm {

/// What a drone may do.
struct motion_limits {
    double max_vel = 0.35;             ///< its top speed, m/s
    double max_accel = 0;              ///< m/s^2; 0: none (a step changes the velocity at once, as the paper's)
    bool normalise_diagonals = false;  ///< a table's diagonal moves at max_vel (false: sqrt(2) or sqrt(3) faster)
};

/// The keys `max_accel` and `normalise_diagonals` (each drone declares its own `max_vel`).
[[nodiscard]] maf::config_keys motion_keys();
/// `max_accel` and `normalise_diagonals` of a drone's config, beside its `max_vel`. Throws config_error.
[[nodiscard]] motion_limits read_motion_limits(config_reader& config, double max_vel);

/// One step's motion: the velocity flown, and the action's name as the records and the viewer show it.
struct motion_step {
    vec3 velocity;
    std::string_view action;  ///< a table action's name; for a continuous action its nearest direction's
    bool off_table = false;   ///< not the action's velocity at max_vel: a continuous action, or max_accel's limit
};

/// The table action whose direction is nearest to `v`'s (largest cosine, the first of equals); STOP below
/// 1 mm/s.
[[nodiscard]] std::size_t nearest_action(const action_table& table, vec3 v) noexcept;

/// One drone's motion, step after step.
class drone_motion {
public:
    drone_motion(const action_table& table, motion_limits limits) : table_(&table), limits_(limits) {}
    /// The motion of a step of `dt` seconds on `a`. A 2D drone flies level (vz 0). Throws std::runtime_error for
    /// a table action beyond the table, or a continuous action that is not finite.
    [[nodiscard]] motion_step next(const action_id& a, double dt);
    /// The velocity of the last step.
    [[nodiscard]] vec3 velocity() const noexcept { return velocity_; }
    [[nodiscard]] const motion_limits& limits() const noexcept { return limits_; }

private:
    const action_table* table_;
    motion_limits limits_;
    vec3 velocity_{};
};

/// The controller's action on `o` and its motion for a step of `dt` (the observation's table is the motion's).
[[nodiscard]] motion_step decide(drone_controller& controller, const drone_observation& o, drone_motion& motion,
                                 double dt);

}  // namespace maf::swarm
