#pragma once
// A picture of one field: heatmap, 3x3 pooling grid with its values, and the chosen action.

#include <filesystem>
#include <span>
#include <string_view>

#include "maf/swarm/controller.hpp"

using cairo_t = struct _cairo;  // NOLINT(bugprone-reserved-identifier): cairo's own name for its context

namespace maf::record {

/// Draws the size x size `field` as a heatmap in the square (x, y, side) of `c`: +x right, +y up.
void draw_field_heatmap(cairo_t* c, double x, double y, double side, std::span<const float> field, int size);

/// Writes `file` (PNG): the size x size `field` (row 0 at the bottom: +y up, +x right), the pooling grid,
/// the nine pooled values and `action`. Throws std::runtime_error when the file cannot be written.
void write_field_png(const std::filesystem::path& file, std::span<const float> field, int size,
                     const swarm::pooled& pooled, swarm::action action, std::string_view title);

}  // namespace maf::record
