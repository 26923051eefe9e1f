#pragma once
// The states a field-modulation swarm publishes: drones on `drones_channel`, the world on `world_channel`.

#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "maf/communicator.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

inline constexpr std::string_view drones_channel = "drones";
inline constexpr std::string_view world_channel = "world";

/// The cells a side of a field of `cells` values: a square's (2D) or a cube's (`dimensions` 3).
[[nodiscard]] inline std::size_t field_side(std::size_t cells, int dimensions) {
    const auto c = static_cast<double>(cells);
    return static_cast<std::size_t>(std::lround(dimensions == 3 ? std::cbrt(c) : std::sqrt(c)));
}

/// A drone's published state (VirtualDrone2D, CFDrone2D): its position, its last action and, when it
/// shares it, its field.
struct drone_state {
    static constexpr std::string_view type_name = "DroneState";
    double x = 0;
    double y = 0;
    double z = 0;
    std::string action = "STOP";  ///< an action name (maf/swarm/action.hpp)
    std::vector<float> field;     ///< row-major size x size (84 x 84 by default), or size^3 (3D), or empty
    int field_dimensions = 2;     ///< 3: `field` is a 3D drone's cube ([z][y][x]); encoded only then
    /// The velocity it flew in its last step (m/s) when that is not its action's at max_vel: a continuous action,
    /// or one that max_accel limited (docs/continuous-actions.md). Encoded as vx, vy, vz only then.
    std::optional<vec3> velocity{};

    /// The fast path of its codec: a process of the reference's layout decodes every moving neighbour's state
    /// every period. Reads what from_json reads, tested against it.
    class reader;
};

class drone_state::reader final : public state_reader<drone_state> {
    bool number(std::string_view key, double value) override {
        if (key == "field_dimensions") {
            state.field_dimensions = value == 3 ? 3 : 2;
            return true;
        }
        if (key == "vx" || key == "vy" || key == "vz") {
            auto& v = state.velocity ? *state.velocity : state.velocity.emplace();
            (key == "vx" ? v.x : key == "vy" ? v.y : v.z) = value;
            return true;
        }
        double* to = key == "x" ? &state.x : key == "y" ? &state.y : key == "z" ? &state.z : nullptr;
        if (to == nullptr) {
            return false;
        }
        *to = value;
        seen_ |= key == "x" ? 1U : key == "y" ? 2U : 4U;
        return true;
    }
    bool text(std::string_view key, std::string& value) override {
        if (key != "action") {
            return false;
        }
        state.action = value;
        seen_ |= 8U;
        return true;
    }
    bool array(std::string_view key) override {
        if (key != "field" || (seen_ & 16U) != 0) {
            return false;
        }
        seen_ |= 16U;
        return true;
    }
    bool element(std::string_view /*key*/, double value) override {
        state.field.push_back(static_cast<float>(value));
        return true;
    }
    [[nodiscard]] bool complete() const override { return seen_ == 31U; }

    unsigned seen_ = 0;
};

/// A 3D world's floor and ceiling, and the height of each point of interest (`points_z[k]` of
/// `points_of_interest[k]`).
struct world_heights {
    double z_min = 0;
    double z_max = 2;
    std::vector<double> points_z;
};

/// What an environment publishes (FieldModulationEnvironment): the walls and the points of interest, and in a
/// 3D world their heights. A 2D world (no `heights`) encodes as it always has; a 3D one adds `z_min` and
/// `z_max` to `space_limit` and `z` to every point.
struct world_state {
    static constexpr std::string_view type_name = "FieldModulationState";
    limits space_limit;
    std::vector<vec2> points_of_interest;
    std::optional<world_heights> heights;
};

inline void to_json(json& j, const drone_state& s) {
    j = json{{"x", s.x}, {"y", s.y}, {"z", s.z}, {"action", s.action}, {"field", s.field}};
    if (s.field_dimensions == 3) {
        j["field_dimensions"] = 3;
    }
    if (s.velocity) {
        j["vx"] = s.velocity->x;
        j["vy"] = s.velocity->y;
        j["vz"] = s.velocity->z;
    }
}
inline void from_json(const json& j, drone_state& s) {
    j.at("x").get_to(s.x);
    j.at("y").get_to(s.y);
    j.at("z").get_to(s.z);
    j.at("action").get_to(s.action);
    j.at("field").get_to(s.field);
    s.field_dimensions = j.value("field_dimensions", 2) == 3 ? 3 : 2;
    s.velocity.reset();
    if (j.contains("vx")) {
        s.velocity = vec3{j.at("vx").get<double>(), j.value("vy", 0.0), j.value("vz", 0.0)};
    }
}

inline void to_json(json& j, const world_state& s) {
    j = json{{"space_limit",
              {{"x_min", s.space_limit.x_min},
               {"x_max", s.space_limit.x_max},
               {"y_min", s.space_limit.y_min},
               {"y_max", s.space_limit.y_max}}},
             {"points_of_interest", s.points_of_interest}};
    if (s.heights) {
        j["space_limit"]["z_min"] = s.heights->z_min;
        j["space_limit"]["z_max"] = s.heights->z_max;
        auto& points = j["points_of_interest"];
        for (std::size_t k = 0; k < points.size() && k < s.heights->points_z.size(); ++k) {
            points[k]["z"] = s.heights->points_z[k];
        }
    }
}
inline void from_json(const json& j, world_state& s) {
    const auto& l = j.at("space_limit");
    s.space_limit = {l.at("x_min").get<double>(), l.at("x_max").get<double>(), l.at("y_min").get<double>(),
                     l.at("y_max").get<double>()};
    j.at("points_of_interest").get_to(s.points_of_interest);
    s.heights.reset();
    if (l.contains("z_min")) {
        world_heights h{l.at("z_min").get<double>(), l.at("z_max").get<double>(), {}};
        for (const auto& p : j.at("points_of_interest")) {
            h.points_z.push_back(p.at("z").get<double>());
        }
        s.heights = std::move(h);
    }
}

}  // namespace maf::swarm
