#pragma once
// The viewer's compact encoding, shared by live runs and replays (docs/viewer.md): positions in
// millimetres as flat integer arrays, actions as one digit per agent, fields as base64 bytes.

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "maf/swarm/geometry.hpp"

namespace maf::viewer {

using json = nlohmann::json;

/// [x0, y0, x1, y1, ...] in whole millimetres, clamped to +-swarm::max_coordinate_m (NaN as 0).
[[nodiscard]] json millimetres(std::span<const swarm::vec2> points);
/// [v0, v1, ...] in whole millimetres, clamped alike: the heights of a 3D run's agents or points.
[[nodiscard]] json millimetres(std::span<const double> values);
/// The actions the viewer knows, by number: the 2D table's nine (k = 3 i + j of docs/perception.md), then the
/// 3D table's 18 others (the DOWN and UP moves, in the 3D table's order).
[[nodiscard]] std::span<const std::string_view> viewer_actions() noexcept;
/// One character per agent: '0' + the action's number in viewer_actions() ('0' to '8' in 2D, up to 'J' in
/// 3D), '4' (STOP) when unknown.
[[nodiscard]] char action_digit(std::string_view action);
/// viewer_actions(), for the page.
[[nodiscard]] json action_names();
/// The 3D table's 27 names in its own order (k = 9 l + 3 i + j), that of a 3D field frame's `pooled`.
[[nodiscard]] json spatial_action_names();
[[nodiscard]] json limits_json(const swarm::limits& l);
/// A 3D world's walls with its floor and ceiling (`z_min`, `z_max`).
[[nodiscard]] json limits_json(const swarm::box& b);
/// One field frame: {"agent", "t", "n", "min", "max", "data" (n*n bytes, base64, row-major, 0 = min,
/// 255 = max), "pooled" (3x3 sums, row-major), "action" (what the agent did)}.
[[nodiscard]] std::string field_frame(std::string_view agent, double t, std::span<const float> field, int n,
                                      std::string_view action);
/// One field frame of a 3D drone's n^3 cube ([z][y][x]): {"agent", "t", "n", "dimensions": 3, "min", "max" (of
/// the cube), "slices" (the three central planes, n*n bytes each in base64, scaled as in 2D: "xy" at z = n / 2,
/// rows along y; "xz" at y = n / 2, rows along z; "yz" at x = n / 2, rows along z), "pooled" (the 27 3x3x3
/// sums, in the 3D table's order), "action"}.
[[nodiscard]] std::string field_frame_3d(std::string_view agent, double t, std::span<const float> cube, int n,
                                         std::string_view action);

}  // namespace maf::viewer
