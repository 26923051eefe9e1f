#pragma once
// VirtualDrone2D: the simulated drone of the field-modulation experiments.

#include <memory>
#include <string>
#include <utility>

#include "maf/component.hpp"
#include "maf/swarm/controller.hpp"
#include "maf/swarm/drone.hpp"
#include "swarm/motion.hpp"
#include "swarm/senses.hpp"

namespace maf::swarm {

/// VirtualDrone2D (docs/perception.md, "Simulated drone"): each step its controller picks an action from
/// the current state; it moves by velocity * period at `default_height`, perceives the field at its new
/// position from the others' latest positions and the environment, and publishes its state. It holds its
/// position after `total_time` seconds. It starts at `initial_position` (a point, or a placement rule over
/// the copies of its entry: swarm/placement.hpp).
///
/// The copies of one `count` entry step as a block (docs/kernel.md): a range of them reads the tick's indexes
/// once and publishes in one batch, each drone doing what its own step does.
class virtual_drone : public agent, public block_steppable {
public:
    static constexpr double default_delay_ms = 100;
    static constexpr int dimensions = 2;
    explicit virtual_drone(component_args& args) : virtual_drone(args, planar_table) {}
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    [[nodiscard]] bool joins(const component& other) const override;
    void step_block(std::span<component* const> members, std::span<context* const> contexts, context& range,
                    const tick& t) override;
    [[nodiscard]] std::size_t published_bytes() const override { return senses_.published_bytes(); }
    [[nodiscard]] std::size_t memory_bytes() const override {
        return senses_.memory_bytes() + controller_->memory_bytes();
    }

protected:
    /// A drone of the family of `table`: planar_table (VirtualDrone2D) or spatial_table (VirtualDrone3D).
    virtual_drone(component_args& args, const action_table& table);

private:
    /// A step from `from`; false when it is over (`total_time`) and publishes nothing.
    [[nodiscard]] bool advance(drone_senses::reads& from, const tick& t);
    /// What a step of it will read, asked of the CPU ahead (drone_senses::prefetch).
    void prefetch(bool near) const noexcept;

    const action_table& table_;
    std::unique_ptr<drone_controller> controller_;
    std::string id_;
    double period_s_ = 0;  // from the context, in init
    drone_motion motion_;
    double default_height_;
    double total_time_s_;
    std::pair<double, double> altitude_band_{0, 0};  // 3D: the heights it keeps to
    drone_senses senses_;
    drone_state state_;
};

/// VirtualDrone3D (docs/perception-3d.md): VirtualDrone2D in 3D. Its field is the 84^3 cube, its controller
/// chooses among the 27 actions (a 2D controller's actions fly it level), and it moves along z too, never
/// leaving its `altitude_band` {min, max} (0.2 to 2 m). It starts at `initial_position`'s z, or at
/// `default_height` where that has none. Its field is kept and published only when `record_field` and
/// `publish_field` say so (84^3 floats a step).
class virtual_drone_3d final : public virtual_drone {
public:
    static constexpr int dimensions = 3;
    explicit virtual_drone_3d(component_args& args) : virtual_drone(args, spatial_table) {}
    [[nodiscard]] static maf::config_keys config_keys();
};

}  // namespace maf::swarm
