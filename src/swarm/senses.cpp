#include "swarm/senses.hpp"

#include <fmt/format.h>

#include "swarm/readers.hpp"

namespace maf::swarm {

namespace {

/// The drone's perception; its tables are shared by every drone of the run with the same parameters.
field::perception drone_perception(component_args& args, const drone_controller* controller) {
    field::params p = read_perception(args.config);
    if (const auto* pc = dynamic_cast<const pooling_controller*>(controller)) {
        p.pooling = pc->pooling();
    }
    const std::string key =
        fmt::format("field.tables {} {} {} {} {} {} {} {} {}", p.vicinity.x, p.vicinity.y, p.size, p.clip_size_factor,
                    p.sigma, p.neighbour_amplitude, p.poi_amplitude, p.wall_value, static_cast<int>(p.pooling));
    return field::perception(
        args.shared.get<field::perception_tables>(key, [&] { return std::make_shared<field::perception_tables>(p); }));
}

constexpr double grid_cell_m = 0.5;

}  // namespace

std::shared_ptr<const drone_index> make_drone_index(const std::vector<entry_view<drone_state>>& drones) {
    auto index = std::make_shared<drone_index>();
    index->ids.reserve(drones.size());
    index->positions.reserve(drones.size());
    for (const auto& d : drones) {
        index->ids.emplace_back(d.id);
        index->positions.push_back({d.state->x, d.state->y});
    }
    index->grid = spatial_grid(index->positions, grid_cell_m);
    return index;
}

std::shared_ptr<const world_index> make_world_index(const std::vector<entry_view<world_state>>& worlds) {
    auto index = std::make_shared<world_index>();
    if (!worlds.empty()) {
        index->space_limit = worlds.front().state->space_limit;
    }
    for (const auto& w : worlds) {
        index->points.insert(index->points.end(), w.state->points_of_interest.begin(),
                             w.state->points_of_interest.end());
    }
    index->grid = spatial_grid(index->points, grid_cell_m);
    return index;
}

maf::config_keys drone_senses::config_keys() {
    maf::config_keys keys{
        key_of<bool>("record_field", true, "keep the full field each step (false: the 9 pooled values only, faster)"),
        key_of<bool>("publish_field", true, "publish the field with the state, for the viewer and FieldStateLogger"),
    };
    for (auto& k : perception_keys()) {
        keys.push_back(std::move(k));
    }
    return keys;
}

drone_senses::drone_senses(component_args& args, const drone_controller& controller)
    : record_field_(args.config.optional<bool>("record_field", true)),
      publish_field_(args.config.optional<bool>("publish_field", true)),
      perception_(drone_perception(args, &controller)) {}

void drone_senses::init(context& ctx, const std::string& id) {
    // What every step needs is made before the first tick: for 100,000 drones, making it in the first
    // ticks made them several times longer than the others.
    id_ = id;
    place_ = ctx.comm().place_of(drones_channel, id_);
    if (record_field_) {                      // not at construction: `maf validate` builds every component once
        field_.assign(field_values(), 0.0F);  // the initial field is all zeros: the first hill-climbing action is STOP
    }
    published_.reserve(3);  // the committed state, the staged one, the one being written
    neighbours_.reserve(16);
    points_.reserve(16);
}

void drone_senses::perceive(context& ctx, vec2 at, vec2 self) {
    // One index of the world and one of the drones per change of their channel, shared by every drone.
    const auto world = ctx.comm().derive<world_state, world_index>(world_channel, make_world_index);
    const auto drones = ctx.comm().derive<drone_state, drone_index>(drones_channel, make_drone_index);
    const vec2& v = perception_.parameters().vicinity;
    const vec2 lo{at.x - v.x, at.y - v.y};
    const vec2 hi{at.x + v.x, at.y + v.y};
    neighbours_.clear();
    drones->grid.query(lo, hi, [&](std::size_t i, const vec2& p) {
        const bool is_self = p.x == self.x && p.y == self.y && drones->ids[i] == id_;  // ids compared rarely
        if (!is_self) {
            neighbours_.push_back(p);
        }
    });
    points_.clear();
    world->grid.query(lo, hi, [&](std::size_t, const vec2& p) { points_.push_back(p); });
    arena_ = world->space_limit;
    const field::scene s{at, neighbours_, points_, world->space_limit};
    pooled_ = record_field_ ? perception_.field(s, field_) : perception_.pool_only(s);
}

void drone_senses::publish(context& ctx, const drone_state& state) {
    const auto published = published_.next();
    *published = state;
    if (publish_field_) {
        published->field = field_;
    }
    ctx.comm().publish<drone_state>(*place_, published);
}

}  // namespace maf::swarm
