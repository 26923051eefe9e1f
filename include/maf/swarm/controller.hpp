#pragma once
// Writing a drone controller: what VirtualDrone2D and CFDrone2D give their controller each step, and
// what they expect back. A controller written against this header drives either drone unchanged:
//
//   #include <maf/plugin.hpp>
//   #include <maf/swarm/controller.hpp>
//
//   class always_front final : public maf::swarm::drone_controller {
//   public:
//       explicit always_front(maf::config_reader& config) { static_cast<void>(config); }
//       maf::swarm::action predict(const maf::swarm::drone_observation&) override {
//           return maf::swarm::action::front;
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

/// What a drone gives its controller: where it is and what it perceives there.
struct drone_observation {
    vec2 position;                 ///< metres, in the arena's frame
    std::span<const float> field;  ///< row-major size x size (r along y, q along x); empty when decision-only
    swarm::pooled pooled{};        ///< the field pooled 3x3 with the controller's pooling (sum by default)
};

/// The interface of every drone controller (HillClimbingController, GoToPointController,
/// KeyboardController, plugins'): `predict(observation) -> action`.
using drone_controller = controller_of<drone_observation, action>;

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
