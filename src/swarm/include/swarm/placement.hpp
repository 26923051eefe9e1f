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

/// `count` points drawn as uniform_points draws them, each candidate kept only when it is at least
/// `min_separation` from every point kept before (random sequential addition); with 0 they are uniform_points'.
/// Returns fewer points when the count cannot be met: more than max_packed, or 1,000 candidates in a row refused.
[[nodiscard]] std::vector<vec2> separated_points(const limits& area, std::size_t count, std::uint64_t seed,
                                                 double min_separation);

/// An upper bound on how many points `min_separation` apart fit in `area`: the densest packing of disks of
/// that diameter over the area grown by half of it on every side.
[[nodiscard]] std::size_t max_packed(const limits& area, double min_separation);

/// The keys start_position reads, below `initial_position`.
[[nodiscard]] config_keys placement_keys();

/// Where this copy of its entry starts, from the config's `initial_position`:
/// - a point `{x, y, z}` (each 0 by default), the same for every copy;
/// - `{"grid": {x_min, x_max, y_min, y_max}, "z"}`: the entry's copies on a grid of near-square cells over
///   the area, row by row from (x_min, y_min);
/// - `{"uniform": {x_min, x_max, y_min, y_max, "seed", "min_separation"}, "z"}`: separated_points over the
///   area for the entry's copies (seed: the run's by default; min_separation 0.3 m, the paper's collision
///   distance), computed once per run and shared by the copies. A separation the count cannot meet is a
///   config_error.
[[nodiscard]] position3 start_position(component_args& args);

}  // namespace maf::swarm
