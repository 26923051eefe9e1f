#pragma once
// A drone family's discrete actions as data: the table of named actions with their directions, in the order of
// the family's pooled values and of a learned controller's outputs. The 2D family has the paper's nine, the
// 3D family 27 (docs/perception.md, docs/perception-3d.md); records, the viewer, Python's spaces and the
// learning library read the table of the drone they serve.

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

/// One action of a drone family's table: its name in records and in the viewer, and its direction
/// (components -1, 0 or +1 along x, y, z: FRONT +x, LEFT +y, UP +z; STOP is 0).
struct named_action {
    std::string_view name;
    std::array<int, 3> direction;
};

/// The 2D family's nine actions, numbered as the cells of the 3x3 pooling (k = 3 i + j: row i along y from
/// RIGHT to LEFT, column j along x from BACK to FRONT).
inline constexpr std::array<named_action, 9> planar_actions{{
    // clang-format off
    {"BACK_RIGHT", {-1, -1, 0}}, {"RIGHT", {0, -1, 0}}, {"FRONT_RIGHT", {1, -1, 0}},
    {"BACK", {-1, 0, 0}}, {"STOP", {0, 0, 0}}, {"FRONT", {1, 0, 0}},
    {"BACK_LEFT", {-1, 1, 0}}, {"LEFT", {0, 1, 0}}, {"FRONT_LEFT", {1, 1, 0}},
    // clang-format on
}};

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

/// A drone family's action space: its named actions, and whether it moves in 2 or 3 dimensions. Its centre
/// action (size / 2) is STOP, as the centre cell of its pooling.
class action_table {
public:
    constexpr action_table(std::span<const named_action> actions, int dimensions) noexcept
        : actions_(actions), dimensions_(dimensions) {}

    [[nodiscard]] constexpr std::size_t size() const noexcept { return actions_.size(); }
    [[nodiscard]] constexpr int dimensions() const noexcept { return dimensions_; }
    [[nodiscard]] constexpr std::span<const named_action> actions() const noexcept { return actions_; }
    [[nodiscard]] constexpr const named_action& operator[](std::size_t k) const noexcept { return actions_[k]; }
    [[nodiscard]] constexpr std::size_t stop() const noexcept { return actions_.size() / 2; }
    /// The names, in table order.
    [[nodiscard]] std::vector<std::string_view> names() const {
        std::vector<std::string_view> out;
        for (const auto& a : actions_) {
            out.push_back(a.name);
        }
        return out;
    }
    /// The index of the action called `name`, if the table has one.
    [[nodiscard]] constexpr std::optional<std::size_t> find(std::string_view name) const noexcept {
        for (std::size_t k = 0; k < actions_.size(); ++k) {
            if (actions_[k].name == name) {
                return k;
            }
        }
        return std::nullopt;
    }
    /// The velocity of action k at `speed` (m/s): its direction times the speed, so that a diagonal is
    /// sqrt(2) (or sqrt(3)) times faster, as the paper's; `normalise`: every move at `speed`.
    [[nodiscard]] vec3 velocity(std::size_t k, double speed, bool normalise = false) const noexcept {
        const auto& d = actions_[k].direction;
        vec3 v{static_cast<double>(d[0]), static_cast<double>(d[1]), static_cast<double>(d[2])};
        const int moved = std::abs(d[0]) + std::abs(d[1]) + std::abs(d[2]);
        if (normalise && moved > 1) {
            const double norm = std::sqrt(static_cast<double>(moved));
            v.x /= norm;
            v.y /= norm;
            v.z /= norm;
        }
        return {v.x * speed, v.y * speed, v.z * speed};
    }

private:
    std::span<const named_action> actions_;
    int dimensions_;
};

inline constexpr action_table planar_table{planar_actions, 2};
inline constexpr action_table spatial_table{spatial_actions, 3};

/// The table of drones that move in `dimensions` (registration::dimensions): spatial_table for 3, else planar_table.
[[nodiscard]] constexpr const action_table& table_for(int dimensions) noexcept {
    return dimensions == 3 ? spatial_table : planar_table;
}

/// The 2D family's actions by name, in table order; a 2D controller returns one of these.
enum class action : std::uint8_t { back_right, right, front_right, back, stop, front, back_left, left, front_left };

inline constexpr std::size_t action_count = planar_table.size();

/// The 2D action's index in the 2D table.
[[nodiscard]] constexpr std::size_t index_of(action a) noexcept {
    return static_cast<std::size_t>(a);
}

[[nodiscard]] constexpr std::string_view to_string(action a) noexcept {
    return planar_table[static_cast<std::size_t>(a)].name;
}

[[nodiscard]] constexpr std::optional<action> parse_action(std::string_view name) noexcept {
    const auto k = planar_table.find(name);
    return k ? std::optional(static_cast<action>(*k)) : std::nullopt;
}

/// What a drone controller chooses: one action of the drone's table, or a continuous action, a velocity.
/// A 2D `action` converts to it; on a 3D drone it is the level move of the same name (2D action k is 3D action
/// 9 + k), so a 2D controller flies a 3D drone at its height. A controller that knows the table returns
/// `action_id::at(k)`; one that steers returns `action_id::velocity(v)` or `action_id::polar(...)`
/// (docs/continuous-actions.md): the drone flies that velocity with its speed clamped to its `max_vel` (a 2D
/// drone ignores vz), and with `max_accel` its change in a step limited too.
class action_id {
public:
    constexpr action_id(action a) noexcept  // NOLINT(google-explicit-constructor): 2D controllers return `action`
        : index_(static_cast<std::uint8_t>(a)), form_(form::planar) {}
    /// Action k of the drone's own table.
    [[nodiscard]] static constexpr action_id at(std::size_t k) noexcept { return action_id(k, form::indexed); }
    /// Fly at `v` (m/s, the arena's frame: +x FRONT, +y LEFT, +z UP).
    [[nodiscard]] static constexpr action_id velocity(vec3 v) noexcept {
        action_id a(0, form::continuous);
        a.velocity_ = v;
        return a;
    }
    /// Fly at `speed` (m/s) toward `heading` (radians from +x toward +y) and `elevation` (radians above the plane).
    [[nodiscard]] static action_id polar(double speed, double heading, double elevation = 0) noexcept {
        const double level = speed * std::cos(elevation);
        return velocity({level * std::cos(heading), level * std::sin(heading), speed * std::sin(elevation)});
    }
    /// Whether it is a velocity rather than an action of the table.
    [[nodiscard]] constexpr bool continuous() const noexcept { return form_ == form::continuous; }
    /// A continuous action's velocity (m/s).
    [[nodiscard]] constexpr vec3 commanded() const noexcept { return velocity_; }
    /// A table action's index in `table` (which a drone checks against the table's size: a controller may be
    /// wrong).
    [[nodiscard]] constexpr std::size_t in(const action_table& table) const noexcept {
        return form_ == form::planar && table.dimensions() == 3 ? table.size() / 3 + index_ : index_;
    }

private:
    enum class form : std::uint8_t { planar, indexed, continuous };
    constexpr action_id(std::size_t k, form f) noexcept : index_(k), form_(f) {}
    std::size_t index_;
    form form_;
    vec3 velocity_{};
};

/// Unit direction of a 2D action: FRONT +x, LEFT +y; diagonals are (±1, ±1) unless normalised.
[[nodiscard]] inline vec2 direction(action a, bool normalise_diagonals = false) noexcept {
    const vec3 v = planar_table.velocity(static_cast<std::size_t>(a), 1.0, normalise_diagonals);
    return {v.x, v.y};
}

}  // namespace maf::swarm
