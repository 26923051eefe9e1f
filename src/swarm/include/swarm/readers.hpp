#pragma once
// Reading the swarm's geometry and perception parameters from a component's config.

#include <optional>
#include <string_view>
#include <utility>

#include "maf/config.hpp"
#include "maf/swarm/geometry.hpp"
#include "swarm/field.hpp"
#include "swarm/field_3d.hpp"

namespace maf::swarm {

/// `{x, y, z}` objects of a config.
[[nodiscard]] vec3 read_xyz_object(config_reader& parent, std::string_view key, vec3 fallback);
/// `{x, y}` objects of a config.
[[nodiscard]] vec2 read_point(config_reader& parent, std::string_view key, vec2 fallback);
/// The rectangle `{x_min, x_max, y_min, y_max}` that `r` reads (walls, the area of a placement rule): each
/// key falls back to `fallback`'s, or is required without one; min < max is checked.
[[nodiscard]] limits read_rect(config_reader r, std::optional<limits> fallback = std::nullopt);
/// The box `{x_min, x_max, y_min, y_max, z_min, z_max}` of a 3D arena, read as `read_rect` reads a rectangle.
[[nodiscard]] box read_box(config_reader r, std::optional<box> fallback = std::nullopt);
/// The keys of a 3D drone's `altitude_band` {min, max} (0.2 to 2 m by default).
[[nodiscard]] config_keys altitude_band_keys();
/// A 3D drone's `altitude_band`: the heights it keeps to while flying, {min, max}; min <= max is checked.
[[nodiscard]] std::pair<double, double> read_altitude_band(config_reader& config);
/// The keys read_perception reads.
[[nodiscard]] config_keys perception_keys();
/// The perception parameters of a drone's config, with the defaults of docs/perception.md.
[[nodiscard]] field::params read_perception(config_reader& config);
/// The 3D perception parameters: those of 2D, with `vicinity_limit` {x, y, z} (docs/perception-3d.md).
[[nodiscard]] field::params_3d read_perception_3d(config_reader& config);

}  // namespace maf::swarm
