#pragma once
// Controllers of the field-modulation drones: pure decision logic, no I/O.

#include "maf/config.hpp"
#include "maf/swarm/controller.hpp"
#include "swarm/field.hpp"

namespace maf::swarm {

/// The paper's hill climber: the pooled cell with the highest reward (config `pooling_function`,
/// "sum" by default, or "avg", "min", "max"); STOP on a flat field.
class hill_climbing final : public drone_controller, public pooling_controller {
public:
    explicit hill_climbing(config_reader& config);
    [[nodiscard]] static maf::config_keys config_keys();
    [[nodiscard]] action_id predict(const drone_observation& o) override {
        return action_id::at(field::decide_index(o.pooled));
    }
    [[nodiscard]] reward pooling() const noexcept override { return pooling_; }

private:
    reward pooling_;
};

/// The continuous hill climber (docs/continuous-actions.md): it steers along the slope of the pooled field, the
/// least-squares plane through the 3x3 (or 3x3x3) pooled sums, at a speed that grows with the slope's contrast
/// (the slope over the largest pooled value, times `gain`) up to `max_speed`, and so falls near a point of
/// interest, where the field is even around the drone; still on a flat field.
class gradient_climbing final : public drone_controller, public pooling_controller {
public:
    explicit gradient_climbing(config_reader& config);
    [[nodiscard]] static maf::config_keys config_keys();
    [[nodiscard]] action_id predict(const drone_observation& o) override;
    [[nodiscard]] reward pooling() const noexcept override { return reward::sum; }

private:
    double max_speed_;
    double gain_;
};

/// Heads for `target_position` along the axis of the largest distance; STOP within `tolerance` (0.1 m) on
/// every axis. A target without z is a 2D one: a 3D drone goes to it at its height.
class go_to_point final : public drone_controller {
public:
    explicit go_to_point(config_reader& config);
    [[nodiscard]] static maf::config_keys config_keys();
    [[nodiscard]] action_id predict(const drone_observation& o) override;

private:
    vec3 target_;
    bool has_z_;
    double tolerance_;
};

}  // namespace maf::swarm
