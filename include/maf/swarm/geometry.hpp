#pragma once
// Geometry of the swarm's arena: points and the walls, in metres (+x FRONT, +y LEFT).

#include <nlohmann/json.hpp>

namespace maf::swarm {

/// The largest coordinate a record may hold, in metres, as the config reader's bound on every number: the
/// viewer sends millimetres as integers, which a browser holds exactly up to 2^53 (9e15 mm).
inline constexpr double max_coordinate_m = 1e12;

/// A point or a direction in the plane.
struct vec2 {
    double x = 0;
    double y = 0;
};

/// The arena walls; the defaults are the paper's arena.
struct limits {
    double x_min = -2.5;
    double x_max = 1.5;
    double y_min = -1.0;
    double y_max = 2.0;
};

/// A point or a direction in space (+z UP).
struct vec3 {
    double x = 0;
    double y = 0;
    double z = 0;
};

/// The arena of a 3D swarm: the walls of `limits` with a floor and a ceiling.
struct box {
    double x_min = -2.5;
    double x_max = 1.5;
    double y_min = -1.0;
    double y_max = 2.0;
    double z_min = 0.0;
    double z_max = 2.0;
};

/// `{"x": .., "y": ..}`, as in experiment files and published states.
inline void to_json(nlohmann::json& j, const vec2& v) {
    j = nlohmann::json{{"x", v.x}, {"y", v.y}};
}
inline void from_json(const nlohmann::json& j, vec2& v) {
    j.at("x").get_to(v.x);
    j.at("y").get_to(v.y);
}

}  // namespace maf::swarm
