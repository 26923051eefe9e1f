#pragma once
// Where the drones of an entry start, and points of interest spread over an area.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "maf/component.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

/// A start position.
struct position3 {
    double x = 0;
    double y = 0;
    double z = 0;
};

/// `count` points drawn uniformly in `area` from `std::mt19937_64(seed)`, x then y of each: the one sampler
/// of uniform placements and of uniformly spread points of interest.
[[nodiscard]] std::vector<vec2> uniform_points(const limits& area, std::size_t count, std::uint64_t seed);

/// Where this copy of its entry starts, from the config's `initial_position`:
/// - a point `{x, y, z}` (each 0 by default), the same for every copy;
/// - `{"grid": {x_min, x_max, y_min, y_max}, "z"}`: the entry's copies on a grid of near-square cells over
///   the area, row by row from (x_min, y_min);
/// - `{"uniform": {x_min, x_max, y_min, y_max, "seed"}, "z"}`: uniform_points over the area for the
///   entry's copies (seed: the run's by default), computed once per run and shared by the copies.
[[nodiscard]] position3 start_position(component_args& args);

}  // namespace maf::swarm
