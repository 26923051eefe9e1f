#include "swarm/senses.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "swarm/readers.hpp"

namespace maf::swarm {

namespace {

/// The pooling the drone's controller asks for (sum when it asks for none).
reward pooling_of(const drone_controller& controller) {
    const auto* pc = dynamic_cast<const pooling_controller*>(&controller);
    return pc != nullptr ? pc->pooling() : reward::sum;
}

/// The 2D perception; its tables are shared by every drone of the run with the same parameters.
field::perception planar_perception(component_args& args, const drone_controller& controller) {
    field::params p = read_perception(args.config);
    p.pooling = pooling_of(controller);
    const std::string key =
        fmt::format("field.tables {} {} {} {} {} {} {} {} {}", p.vicinity.x, p.vicinity.y, p.size, p.clip_size_factor,
                    p.sigma, p.neighbour_amplitude, p.poi_amplitude, p.wall_value, static_cast<int>(p.pooling));
    return field::perception(
        args.shared.get<field::perception_tables>(key, [&] { return std::make_shared<field::perception_tables>(p); }));
}

/// The 3D perception, sharing the tables of its size, clip and sigma (those are all they depend on).
field::perception_3d spatial_perception(component_args& args, const drone_controller& controller) {
    field::params_3d p = read_perception_3d(args.config);
    p.pooling = pooling_of(controller);
    const std::string key = fmt::format("field.tables.3d {} {} {}", p.size, p.clip_size_factor, p.sigma);
    return {p, args.shared.get<field::perception_tables>(
                   key, [&] { return std::make_shared<field::perception_tables>(field::planar_params(p)); })};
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
        index->heights.push_back(d.state->z);
    }
    index->grid = spatial_grid(index->positions, grid_cell_m);
    return index;
}

std::shared_ptr<const world_index> make_world_index(const std::vector<entry_view<world_state>>& worlds) {
    auto index = std::make_shared<world_index>();
    if (!worlds.empty()) {
        index->space_limit = worlds.front().state->space_limit;
        if (const auto& h = worlds.front().state->heights) {
            index->heights = world_heights{h->z_min, h->z_max, {}};
        }
    }
    for (const auto& w : worlds) {
        index->points.insert(index->points.end(), w.state->points_of_interest.begin(),
                             w.state->points_of_interest.end());
        if (index->heights) {
            // A 2D world beside a 3D one: its points at every height (they carry none, so NaN: see perceive).
            const auto& h = w.state->heights;
            for (std::size_t k = 0; k < w.state->points_of_interest.size(); ++k) {
                index->heights->points_z.push_back(h && k < h->points_z.size() ? h->points_z[k] : NAN);
            }
        }
    }
    index->grid = spatial_grid(index->points, grid_cell_m);
    return index;
}

maf::config_keys drone_senses::config_keys(bool spatial) {
    maf::config_keys keys{
        spatial ? key_of<bool>("record_field", false,
                               "keep the full 84^3 field each step (false: the 27 pooled values only)")
                : key_of<bool>("record_field", true,
                               "keep the full field each step (false: the pooled values only, faster)"),
        key_of<bool>("publish_field", !spatial,
                     "publish the field with the state, for the viewer and FieldStateLogger"),
    };
    if (spatial) {
        keys.push_back(key_of<double>("vicinity_limit.z", 0.5, "half-height of the perceived box (m)"));
    }
    for (auto& k : perception_keys()) {
        keys.push_back(std::move(k));
    }
    return keys;
}

drone_senses::drone_senses(component_args& args, const drone_controller& controller, const action_table& table)
    : table_(&table),
      record_field_(args.config.optional<bool>("record_field", table.dimensions() == 2)),
      publish_field_(args.config.optional<bool>("publish_field", table.dimensions() == 2)) {
    if (table.dimensions() == 3) {
        spatial_.emplace(spatial_perception(args, controller));
        size_ = spatial_->parameters().size;
    } else {
        perception_.emplace(planar_perception(args, controller));
        size_ = perception_->parameters().size;
    }
}

void drone_senses::init(context& ctx, const std::string& id) {
    // What every step needs is made before the first tick: for 100,000 drones, making it in the first
    // ticks made them several times longer than the others.
    id_ = id;
    place_ = ctx.comm().place_of(drones_channel, id_);
    if (record_field_) {                      // not at construction: `maf validate` builds every component once
        field_.assign(field_values(), 0.0F);  // the initial field is all zeros: the first hill-climbing action is STOP
    }
    published_.reserve(3);  // the committed state, the staged one, the one being written
}

drone_senses::reads drone_senses::read(context& ctx) {
    // One index of the world and one of the drones per change of their channel, shared by every drone.
    return {ctx.comm().derive<world_state, world_index>(world_channel, make_world_index),
            ctx.comm().derive<drone_state, drone_index>(drones_channel, make_drone_index),
            {},
            {},
            {},
            {}};
}

void drone_senses::perceive(reads& from, vec3 at, vec3 self) {
    if (spatial_) {
        perceive_spatial(from, at, self);
    } else {
        perceive_planar(from, {at.x, at.y}, {self.x, self.y});
    }
}

void drone_senses::perceive_planar(reads& from, vec2 at, vec2 self) {
    const auto& world = from.world;
    const auto& drones = from.drones;
    const vec2& v = perception_->parameters().vicinity;
    const vec2 lo{at.x - v.x, at.y - v.y};
    const vec2 hi{at.x + v.x, at.y + v.y};
    auto& neighbours = from.neighbours;
    neighbours.clear();
    drones->grid.query(lo, hi, [&](std::size_t i, const vec2& p) {
        const bool is_self = p.x == self.x && p.y == self.y && drones->ids[i] == id_;  // ids compared rarely
        if (!is_self) {
            neighbours.push_back(p);
        }
    });
    auto& points = from.points;
    points.clear();
    world->grid.query(lo, hi, [&](std::size_t, const vec2& p) { points.push_back(p); });
    arena_ = world->space_limit;
    const field::scene s{at, neighbours, points, world->space_limit};
    const pooled g = record_field_ ? perception_->field(s, field_) : perception_->pool_only(s);
    std::copy(g.begin(), g.end(), pooled_.begin());
}

void drone_senses::perceive_spatial(reads& from, vec3 at, vec3 self) {
    const auto& world = from.world;
    const auto& drones = from.drones;
    const vec3& v = spatial_->parameters().vicinity;
    const vec2 lo{at.x - v.x, at.y - v.y};
    const vec2 hi{at.x + v.x, at.y + v.y};
    // The grid indexes x and y; the perception keeps what is within the box's height.
    auto& neighbours = from.neighbours_3d;
    neighbours.clear();
    drones->grid.query(lo, hi, [&](std::size_t i, const vec2& p) {
        const double z = drones->heights[i];
        const bool is_self = p.x == self.x && p.y == self.y && z == self.z && drones->ids[i] == id_;
        if (!is_self) {
            neighbours.push_back({p.x, p.y, z});
        }
    });
    auto& points = from.points_3d;
    points.clear();
    world->grid.query(lo, hi, [&](std::size_t i, const vec2& p) {
        const double z = world->heights ? world->heights->points_z[i] : NAN;
        points.push_back({p.x, p.y, std::isnan(z) ? at.z : z});  // a 2D world's points: at every height
    });
    arena_ = world->space_limit;
    box space{arena_.x_min, arena_.x_max, arena_.y_min, arena_.y_max, -world_index::inf, world_index::inf};
    if (world->heights) {  // a 2D world has no floor and no ceiling
        space.z_min = world->heights->z_min;
        space.z_max = world->heights->z_max;
    }
    const field::scene_3d s{at, neighbours, points, space};
    pooled_ = record_field_ ? spatial_->field(s, field_) : spatial_->pool_only(s);
}

std::shared_ptr<const drone_state> drone_senses::publishable(const drone_state& state) {
    const auto published = published_.next();
    *published = state;
    if (publish_field_) {
        published->field = field_;
        published->field_dimensions = table_->dimensions();
    }
    return published;
}

void drone_senses::publish(context& ctx, const drone_state& state) {
    ctx.comm().publish<drone_state>(*place_, publishable(state));
}

communicator::staged_state drone_senses::staged(const drone_state& state) {
    return {&*place_, publishable(state), &codec_of<drone_state>()};
}

}  // namespace maf::swarm
