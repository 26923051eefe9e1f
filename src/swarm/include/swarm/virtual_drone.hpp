#pragma once
// VirtualDrone2D: the simulated drone of the field-modulation experiments.

#include <memory>
#include <string>

#include "maf/component.hpp"
#include "maf/swarm/controller.hpp"
#include "maf/swarm/drone.hpp"
#include "swarm/senses.hpp"

namespace maf::swarm {

/// VirtualDrone2D (docs/perception.md, "Simulated drone"): each step its controller picks an action from
/// the current state; it moves by velocity * period at `default_height`, perceives the field at its new
/// position from the others' latest positions and the environment, and publishes its state. It holds its
/// position after `total_time` seconds. It starts at `initial_position` (a point, or a placement rule over
/// the copies of its entry: swarm/placement.hpp).
class virtual_drone final : public agent {
public:
    static constexpr double default_delay_ms = 100;
    explicit virtual_drone(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    [[nodiscard]] std::size_t published_bytes() const override { return senses_.published_bytes(); }
    [[nodiscard]] std::size_t memory_bytes() const override {
        return senses_.memory_bytes() + controller_->memory_bytes();
    }

private:
    std::unique_ptr<drone_controller> controller_;
    std::string id_;
    double period_s_ = 0;  // from the context, in init
    double max_vel_;
    double default_height_;
    double total_time_s_;
    bool normalise_diagonals_;
    drone_senses senses_;
    drone_state state_;
};

}  // namespace maf::swarm
