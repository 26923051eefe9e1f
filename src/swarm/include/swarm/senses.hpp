#pragma once
// What a drone of the field-modulation swarm perceives, and how it publishes itself: the part that
// VirtualDrone2D and CFDrone2D share.

#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "maf/component.hpp"
#include "maf/swarm/controller.hpp"
#include "maf/swarm/drone.hpp"
#include "maf/swarm/spatial_grid.hpp"
#include "swarm/field.hpp"
#include "swarm/field_3d.hpp"

namespace maf::swarm {

/// Every drone's latest position, indexed for neighbour lookups (built once per change of the drone
/// channel and shared by every drone of the process).
struct drone_index {
    std::vector<std::string> ids;  ///< in id order
    std::vector<vec2> positions;
    std::vector<double> heights;  ///< each drone's z
    spatial_grid grid{{}, 1.0};
};
[[nodiscard]] std::shared_ptr<const drone_index> make_drone_index(const std::vector<entry_view<drone_state>>& drones);

/// The environments' walls and points of interest, indexed.
struct world_index {
    static constexpr double inf = std::numeric_limits<double>::infinity();
    limits space_limit{-inf, inf, -inf, inf};  // no environment yet: no walls
    std::vector<vec2> points;
    /// A 3D world's floor, ceiling and points' heights; a 2D world has none (its points are at every height).
    std::optional<world_heights> heights;
    spatial_grid grid{{}, 1.0};
};
[[nodiscard]] std::shared_ptr<const world_index> make_world_index(const std::vector<entry_view<world_state>>& worlds);

/// A drone's perception and publishing (config: the perception parameters, `record_field`,
/// `publish_field`), in 2D (docs/perception.md) or 3D (docs/perception-3d.md). Its lookup tables are shared by
/// every drone of the run with the same parameters.
class drone_senses {
public:
    /// `table`: the drone family's, planar_table or spatial_table. A 3D drone's field is recorded and
    /// published only when its config asks (84^3 floats a step).
    drone_senses(component_args& args, const drone_controller& controller, const action_table& table = planar_table);
    /// The keys it reads: `record_field`, `publish_field` and the perception parameters; `spatial`: those of
    /// a 3D drone (its field off by default).
    [[nodiscard]] static maf::config_keys config_keys(bool spatial = false);
    /// Before the first step: where to publish, and buffers.
    void init(context& ctx, const std::string& id);
    /// The field at `at` from the others' latest positions and the environment; `self` is where this drone
    /// was published last (so it is not its own neighbour). A 2D drone perceives in x and y (docs/perception.md);
    /// a 3D drone the view box around it (docs/perception-3d.md; a 2D world's points at every height, the
    /// arena's floor and ceiling).
    void perceive(context& ctx, vec3 at, vec3 self) {
        auto from = read(ctx);
        perceive(from, at, self);
    }
    /// What a perception reads from the communicator: the tick's indexes of the world and the drones, the same
    /// for every drone of a tick (a block reads them once for a range of drones), and the buffers its scene is
    /// gathered in, which a range's drones share rather than each holding its own.
    struct reads {
        std::shared_ptr<const world_index> world;
        std::shared_ptr<const drone_index> drones;
        std::vector<vec2> neighbours;
        std::vector<vec2> points;
        std::vector<vec3> neighbours_3d;
        std::vector<vec3> points_3d;
    };
    [[nodiscard]] static reads read(context& ctx);
    void perceive(reads& from, vec3 at, vec3 self);
    [[nodiscard]] drone_observation observation(vec3 position) const {
        return {position, field_, std::span<const double>(pooled_.data(), table_->size()), table_};
    }
    /// The environment's walls at the last perception (infinite before an environment published them).
    [[nodiscard]] const limits& arena() const noexcept { return arena_; }
    /// Publishes `state` (with the field when `publish_field`).
    void publish(context& ctx, const drone_state& state);
    /// The same publish, for a batch (`communicator::publish_all` of the context it was initialised with, or of
    /// another member of its cohort).
    [[nodiscard]] communicator::staged_state staged(const drone_state& state);
    /// Asks the CPU for what the next perception and publish read of this drone: `near` the buffers a step
    /// reaches through pointers, else its own lines (which hold those pointers). A block prefetches the drones it
    /// steps next.
    void prefetch(bool near) const noexcept {
        if (near) {
            published_.prefetch();
            return;
        }
        __builtin_prefetch(this);
        __builtin_prefetch(pooled_.data());
        __builtin_prefetch(&published_);
    }
    /// The field, and when it is published the copies in the committed and the staged states (measured: 2.9
    /// fields a drone with publish_field, 1.1 without).
    /// A state's position, action and id, and the field when it is published.
    [[nodiscard]] std::size_t published_bytes() const noexcept {
        constexpr std::size_t state_bytes = 64;
        return state_bytes + (publish_field_ ? field_values() * sizeof(float) : 0);
    }
    [[nodiscard]] std::size_t memory_bytes() const noexcept {
        return record_field_ ? field_values() * sizeof(float) * (publish_field_ ? 3 : 1) : 0;
    }

private:
    void perceive_planar(reads& from, vec2 at, vec2 self);
    void perceive_spatial(reads& from, vec3 at, vec3 self);
    [[nodiscard]] std::shared_ptr<const drone_state> publishable(const drone_state& state);
    [[nodiscard]] std::size_t field_values() const noexcept {
        const auto n = static_cast<std::size_t>(size_);
        return spatial_ ? n * n * n : n * n;
    }
    std::string id_;
    const action_table* table_;
    bool record_field_;  ///< materialise the field (else decide from pooled values only)
    bool publish_field_;
    int size_;
    std::optional<field::perception> perception_;  // 2D
    std::optional<field::perception_3d> spatial_;  // 3D
    std::vector<float> field_;
    std::array<double, 27> pooled_{};  // the first table_->size() of them
    limits arena_{-world_index::inf, world_index::inf, -world_index::inf, world_index::inf};
    state_buffers<drone_state> published_;
    std::optional<communicator::place> place_;  // where it publishes, looked up once in init()
};

}  // namespace maf::swarm
