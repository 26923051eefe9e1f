#pragma once
// Writing a drone controller: what VirtualDrone2D, VirtualDrone3D and CFDrone2D give their controller each
// step, and what they expect back. A controller written against this header drives any of them unchanged
// (one returning a 2D `action` flies a 3D drone level; `o.actions` is the drone's table):
//
//   #include <maf/plugin.hpp>
//   #include <maf/swarm/controller.hpp>
//
//   class always_front final : public maf::swarm::drone_controller {
//   public:
//       explicit always_front(maf::config_reader& config) { static_cast<void>(config); }
//       maf::swarm::action_id predict(const maf::swarm::drone_observation&) override {
//           return maf::swarm::action::front;  // or action_id::at(k), action k of o.actions
//       }
//   };
//   MAF_PLUGIN(registry) { registry.add<always_front>("AlwaysFront", "flies to +x, forever"); }
//
// The drone calls `init` from its own `init` and `predict` once per step, from one thread at a time.

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string_view>

#include "maf/component.hpp"
#include "maf/swarm/action.hpp"
#include "maf/swarm/geometry.hpp"

namespace maf::swarm {

/// The field pooled 3x3, in action order (index 3 i + j: i along y, j along x; see action.hpp).
using pooled = std::array<double, action_count>;

/// The index of pooled cell (row i, column j), 0 <= i, j < 3.
[[nodiscard]] constexpr std::size_t pooled_index(int i, int j) noexcept {
    return 3 * static_cast<std::size_t>(i) + static_cast<std::size_t>(j);
}

/// The cells of one pooled block of a field of `size` cells per side in `dimensions` (2 or 3): (size / 3)^2 or
/// (size / 3)^3. A pooled sum over it is the block's mean (what DQNController and maf.ParallelEnv see).
[[nodiscard]] constexpr double pooled_block_cells(int size, int dimensions) noexcept {
    const int side = size / 3;
    const double area = 1.0 * side * side;
    return dimensions == 3 ? area * side : area;
}

/// How the 84x84 field is pooled into 3x3 cells (the paper's "reward function").
enum class reward { sum, avg, min, max };

[[nodiscard]] constexpr std::optional<reward> parse_reward(std::string_view name) noexcept {
    if (name == "sum") {
        return reward::sum;
    }
    if (name == "avg") {
        return reward::avg;
    }
    if (name == "min") {
        return reward::min;
    }
    if (name == "max") {
        return reward::max;
    }
    return std::nullopt;
}

/// What a drone gives its controller: where it is, what it perceives there, and its family's actions.
struct drone_observation {
    vec3 position;                   ///< metres, in the arena's frame (a 2D drone's z is its height)
    std::span<const float> field;    ///< row-major, 84x84 (2D: r along y, q along x) or 84^3 (3D: s along z
                                     ///< first); empty when decision-only
    std::span<const double> pooled;  ///< the field pooled 3x3 (or 3x3x3) with the controller's pooling (sum by
                                     ///< default): one value per action, in table order
    const action_table* actions = &planar_table;  ///< the drone's action table: 9 actions in 2D, 27 in 3D
};

/// The interface of every drone controller (HillClimbingController, GoToPointController,
/// KeyboardController, plugins'): `predict(observation) -> action_id`, an action of the observation's table
/// (a 2D `action` converts to it).
using drone_controller = controller_of<drone_observation, action_id>;

/// A drone controller that decides on pooled values derives from this too to choose how the drone pools.
class pooling_controller {
public:
    pooling_controller() = default;
    pooling_controller(const pooling_controller&) = delete;
    pooling_controller& operator=(const pooling_controller&) = delete;
    virtual ~pooling_controller() = default;
    [[nodiscard]] virtual reward pooling() const noexcept = 0;
};

}  // namespace maf::swarm
