#pragma once
// Controllers of the field-modulation drones: pure decision logic, no I/O.

#include <functional>
#include <span>

#include "field/field.hpp"
#include "maf/component.hpp"
#include "maf/registry.hpp"

namespace maf::control {

/// What a drone gives its controller: where it is and what it perceives.
struct drone_observation {
    field::vec2 position;
    std::span<const float> field;  ///< empty when the drone runs decision-only
    field::pooled pooled{};        ///< the field pooled 3x3 with the controller's pooling function
};

using drone_controller = controller_of<drone_observation, field::action>;

/// A controller that decides on pooled fields says which reward function the drone should pool with.
class pooling_controller {
public:
    virtual ~pooling_controller() = default;
    [[nodiscard]] virtual field::reward pooling() const noexcept = 0;
};

/// The paper's hill climber: the pooled cell with the highest reward (config `pooling_function`,
/// "sum" by default, or "avg", "min", "max"); STOP on a flat field.
class hill_climbing final : public drone_controller, public pooling_controller {
public:
    explicit hill_climbing(config_reader& config);
    [[nodiscard]] field::action predict(const drone_observation& o) override { return field::decide(o.pooled); }
    [[nodiscard]] field::reward pooling() const noexcept override { return pooling_; }

private:
    field::reward pooling_;
};

/// Heads for `target_position` along the axis of the larger distance; STOP within `tolerance` (0.1 m).
class go_to_point final : public drone_controller {
public:
    explicit go_to_point(config_reader& config);
    [[nodiscard]] field::action predict(const drone_observation& o) override;

private:
    field::vec2 target_;
    double tolerance_;
};

void register_classes(registry& r);

}  // namespace maf::control
