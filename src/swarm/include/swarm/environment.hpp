#pragma once
// FieldModulationEnvironment: the arena of the field-modulation experiments.

#include "maf/component.hpp"
#include "maf/swarm/drone.hpp"

namespace maf::swarm {

/// FieldModulationEnvironment: the walls (`space_limit`) and the points of interest (`modulations`: a list
/// of {x, y}, or {"uniform": {count, x_min, x_max, y_min, y_max, seed}}), rotated by `theta` degrees
/// counter-clockwise about `rotation_center` before each publish.
class field_environment final : public environment {
public:
    static constexpr double default_delay_ms = 100;
    explicit field_environment(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void step(context& ctx, const tick& t) override;

private:
    world_state world_;
    vec2 center_;
    double theta_rad_;
};

}  // namespace maf::swarm
