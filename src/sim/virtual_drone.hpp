#pragma once
// The simulated drone and the environment of the field-modulation experiments.

#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controllers.hpp"
#include "field/field.hpp"
#include "maf/component.hpp"
#include "maf/registry.hpp"
#include "sim/spatial_grid.hpp"
#include "sim/swarm.hpp"

namespace maf::swarm {

/// Every drone's latest position, indexed for neighbour lookups (built once per tick, shared).
struct drone_index {
    std::vector<std::string> ids;  ///< in id order
    std::vector<field::vec2> positions;
    spatial_grid grid{{}, 1.0};
};
[[nodiscard]] std::shared_ptr<const drone_index> make_drone_index(const std::vector<entry_view<drone_state>>& drones);

/// The environments' walls and points of interest, indexed.
struct world_index {
    static constexpr double inf = std::numeric_limits<double>::infinity();
    field::limits space_limit{-inf, inf, -inf, inf};  // no environment yet: no walls
    std::vector<field::vec2> points;
    spatial_grid grid{{}, 1.0};
};
[[nodiscard]] std::shared_ptr<const world_index> make_world_index(const std::vector<entry_view<world_state>>& worlds);

/// What a drone of the field-modulation swarm perceives and how it publishes itself: the part that
/// VirtualDrone2D and CFDrone2D share (config: the perception parameters, `record_field`, `publish_field`).
class drone_senses {
public:
    drone_senses(component_args& args, const control::drone_controller& controller);
    /// Before the first step: where to publish, and buffers.
    void init(context& ctx, const std::string& id);
    /// The field at `at` from the others' latest positions and the environment; `self` is where this drone
    /// was published last (so it is not its own neighbour).
    void perceive(context& ctx, field::vec2 at, field::vec2 self);
    [[nodiscard]] control::drone_observation observation(field::vec2 position) const {
        return {position, field_, pooled_};
    }
    /// Publishes `state` (with the field when `publish_field`).
    void publish(context& ctx, const drone_state& state);

private:
    std::string id_;
    bool record_field_;  ///< materialise the field (else decide from pooled values only)
    bool publish_field_;
    field::perception perception_;
    std::vector<float> field_;
    field::pooled pooled_{};
    std::vector<field::vec2> neighbours_;
    std::vector<field::vec2> points_;
    state_buffers<drone_state> published_;
    std::optional<communicator::place> place_;  // where it publishes, looked up once in init()
};

/// VirtualDrone2D (spec "Simulated drone"): each step its controller picks an action from the current
/// state; it moves by velocity * delay at `default_height`, perceives the field at its new position from
/// the others' latest positions and the environment, and publishes its state. It holds its position
/// after `total_time` seconds.
class virtual_drone final : public agent {
public:
    static constexpr double default_delay_ms = 100;
    explicit virtual_drone(component_args& args);
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;

private:
    std::unique_ptr<control::drone_controller> controller_;
    std::string id_;
    double delay_s_;
    double max_vel_;
    double default_height_;
    double total_time_s_;
    bool normalise_diagonals_;
    drone_senses senses_;
    drone_state state_;
};

/// FieldModulationEnvironment: the walls (`space_limit`) and the points of interest (`modulations`),
/// rotated by `theta` degrees counter-clockwise about `rotation_center` before each publish.
class field_environment final : public environment {
public:
    static constexpr double default_delay_ms = 100;
    explicit field_environment(component_args& args);
    void step(context& ctx, const tick& t) override;

private:
    world_state world_;
    field::vec2 center_;
    double theta_rad_;
};

void register_classes(registry& r);

}  // namespace maf::swarm
