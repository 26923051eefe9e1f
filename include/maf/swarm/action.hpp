#pragma once
// The nine discrete moves of a swarm drone, and the order every controller and record uses.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

/// The actions, numbered as the cells of the 3x3 pooling (k = 3 i + j: row i along y from RIGHT to LEFT,
/// column j along x from BACK to FRONT). This order is the order of `pooled` values and of a learned
/// controller's nine outputs (docs/perception.md).
enum class action : std::uint8_t { back_right, right, front_right, back, stop, front, back_left, left, front_left };

inline constexpr std::size_t action_count = 9;

/// The names in records and in the viewer, in action order: "BACK_RIGHT", ..., "FRONT_LEFT".
inline constexpr std::array<std::string_view, action_count> action_names{
    "BACK_RIGHT", "RIGHT", "FRONT_RIGHT", "BACK", "STOP", "FRONT", "BACK_LEFT", "LEFT", "FRONT_LEFT"};

[[nodiscard]] constexpr std::string_view to_string(action a) noexcept {
    return action_names[static_cast<std::size_t>(a)];
}

[[nodiscard]] constexpr std::optional<action> parse_action(std::string_view name) noexcept {
    for (std::size_t k = 0; k < action_names.size(); ++k) {
        if (action_names[k] == name) {
            return static_cast<action>(k);
        }
    }
    return std::nullopt;
}

/// One action of a drone family's action table: its name in records and in the viewer, and its direction
/// (components -1, 0 or +1: FRONT +x, LEFT +y, UP +z; STOP is 0).
struct named_action {
    std::string_view name;
    std::array<int, 3> direction;
};

/// The 3D family's 27 actions, numbered as the cells of the 3x3x3 pooling (k = 9 l + 3 i + j: l along z from
/// DOWN to UP, i along y, j along x, docs/perception-3d.md). Names put z first, then x, then y
/// ("UP_FRONT_LEFT"); the level l = 1 (k = 9 .. 17) holds the nine 2D actions, named as in 2D.
inline constexpr std::array<named_action, 27> spatial_actions{{
    // clang-format off
    {"DOWN_BACK_RIGHT", {-1, -1, -1}}, {"DOWN_RIGHT", {0, -1, -1}}, {"DOWN_FRONT_RIGHT", {1, -1, -1}},
    {"DOWN_BACK", {-1, 0, -1}}, {"DOWN", {0, 0, -1}}, {"DOWN_FRONT", {1, 0, -1}},
    {"DOWN_BACK_LEFT", {-1, 1, -1}}, {"DOWN_LEFT", {0, 1, -1}}, {"DOWN_FRONT_LEFT", {1, 1, -1}},
    {"BACK_RIGHT", {-1, -1, 0}}, {"RIGHT", {0, -1, 0}}, {"FRONT_RIGHT", {1, -1, 0}},
    {"BACK", {-1, 0, 0}}, {"STOP", {0, 0, 0}}, {"FRONT", {1, 0, 0}},
    {"BACK_LEFT", {-1, 1, 0}}, {"LEFT", {0, 1, 0}}, {"FRONT_LEFT", {1, 1, 0}},
    {"UP_BACK_RIGHT", {-1, -1, 1}}, {"UP_RIGHT", {0, -1, 1}}, {"UP_FRONT_RIGHT", {1, -1, 1}},
    {"UP_BACK", {-1, 0, 1}}, {"UP", {0, 0, 1}}, {"UP_FRONT", {1, 0, 1}},
    {"UP_BACK_LEFT", {-1, 1, 1}}, {"UP_LEFT", {0, 1, 1}}, {"UP_FRONT_LEFT", {1, 1, 1}},
    // clang-format on
}};

/// Unit direction of an action: FRONT +x, LEFT +y; diagonals are (±1, ±1) unless normalised.
[[nodiscard]] inline vec2 direction(action a, bool normalise_diagonals = false) noexcept {
    const auto k = static_cast<int>(a);
    const int column = k % 3;  // j: BACK, -, FRONT along x
    const int row = k / 3;     // i: RIGHT, -, LEFT along y
    vec2 d{static_cast<double>(column - 1), static_cast<double>(row - 1)};
    if (normalise_diagonals && d.x != 0 && d.y != 0) {
        d.x /= std::sqrt(2.0);
        d.y /= std::sqrt(2.0);
    }
    return d;
}

}  // namespace maf::swarm
