#pragma once
// FieldModulationEnvironment: the arena of the field-modulation experiments.

#include "maf/component.hpp"
#include "maf/swarm/drone.hpp"

namespace maf::swarm {

/// FieldModulationEnvironment: the walls (`space_limit`) and the points of interest (`modulations`: a list
/// of {x, y}, or {"uniform": {count, x_min, x_max, y_min, y_max, seed}}), rotated by `theta` degrees
/// counter-clockwise about `rotation_center` before each publish. A world whose space_limit has a floor or a
/// ceiling (z_min, z_max) or whose points have z is 3D (docs/perception-3d.md): its points turn about
/// `rotation_axis` ({0, 0, 1} by default) through `rotation_center` {x, y, z}.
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
    double center_z_ = 0;  // 3D: the rotation centre's z and the unit axis
    vec3 axis_{0, 0, 1};
};

}  // namespace maf::swarm
