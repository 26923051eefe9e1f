#pragma once
// The states of the field-modulation swarm, as published through a communicator.

#include <string>
#include <string_view>
#include <vector>

#include "field/field.hpp"
#include "maf/config.hpp"

namespace maf::swarm {

inline constexpr std::string_view drones_channel = "drones";
inline constexpr std::string_view world_channel = "world";

/// A drone's published state: its position, its last action and (when it shares it) its field.
struct drone_state {
    static constexpr std::string_view type_name = "DroneState";
    double x = 0;
    double y = 0;
    double z = 0;
    std::string action = "STOP";
    std::vector<float> field;  ///< row-major field_size x field_size, or empty
};
void to_json(json& j, const drone_state& s);
void from_json(const json& j, drone_state& s);

/// What FieldModulationEnvironment publishes: the walls and the points of interest.
struct world_state {
    static constexpr std::string_view type_name = "FieldModulationState";
    field::limits space_limit;
    std::vector<field::vec2> points_of_interest;
};
void to_json(json& j, const world_state& s);
void from_json(const json& j, world_state& s);

/// `{x, y}` objects of a config.
[[nodiscard]] field::vec2 read_point(config_reader& parent, std::string_view key, field::vec2 fallback);
[[nodiscard]] field::limits read_limits(config_reader& parent, std::string_view key);
/// The perception parameters of a drone's config, with the spec's defaults.
[[nodiscard]] field::params read_perception(config_reader& config);

}  // namespace maf::swarm

namespace maf::field {
void to_json(json& j, const vec2& v);
void from_json(const json& j, vec2& v);
}  // namespace maf::field
