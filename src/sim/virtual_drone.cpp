#include "sim/virtual_drone.hpp"

#include <cmath>
#include <numbers>
#include <random>

#include <fmt/format.h>

#include "maf/registry.hpp"

namespace maf::swarm {

namespace {

/// The drone's perception; its tables are shared by every drone of the run with the same parameters.
field::perception drone_perception(component_args& args, const control::drone_controller* controller) {
    field::params p = read_perception(args.config);
    if (const auto* pc = dynamic_cast<const control::pooling_controller*>(controller)) {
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

drone_senses::drone_senses(component_args& args, const control::drone_controller& controller)
    : record_field_(args.config.optional<bool>("record_field", true)),
      publish_field_(args.config.optional<bool>("publish_field", true)),
      perception_(drone_perception(args, &controller)) {
    if (record_field_) {
        const auto n = static_cast<std::size_t>(perception_.parameters().size);
        field_.assign(n * n, 0.0F);  // the initial field is all zeros: the first hill-climbing action is STOP
    }
}

void drone_senses::init(context& ctx, const std::string& id) {
    // What every step needs is made before the first tick: for 100,000 drones, making it in the first
    // ticks made them several times longer than the others.
    id_ = id;
    place_ = ctx.comm().place_of(drones_channel, id_);
    published_.reserve(3);  // the committed state, the staged one, the one being written
    neighbours_.reserve(16);
    points_.reserve(16);
}

void drone_senses::perceive(context& ctx, field::vec2 at, field::vec2 self) {
    // One index of the world and one of the drones per change of their channel, shared by every drone.
    const auto world = ctx.comm().derive<world_state, world_index>(world_channel, make_world_index);
    const auto drones = ctx.comm().derive<drone_state, drone_index>(drones_channel, make_drone_index);
    const field::vec2& v = perception_.parameters().vicinity;
    const field::vec2 lo{at.x - v.x, at.y - v.y};
    const field::vec2 hi{at.x + v.x, at.y + v.y};
    neighbours_.clear();
    drones->grid.query(lo, hi, [&](std::size_t i, const field::vec2& p) {
        const bool is_self = p.x == self.x && p.y == self.y && drones->ids[i] == id_;  // ids compared rarely
        if (!is_self) {
            neighbours_.push_back(p);
        }
    });
    points_.clear();
    world->grid.query(lo, hi, [&](std::size_t, const field::vec2& p) { points_.push_back(p); });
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

virtual_drone::virtual_drone(component_args& args)
    : controller_(args.take_controller<control::drone_controller>(
          "a drone controller such as HillClimbingController or GoToPointController")),
      id_(args.config.required<std::string>("agent_id")),
      delay_s_(args.config.positive("delay", default_delay_ms) / 1000),
      max_vel_(args.config.optional<double>("max_vel", 0.35)),
      default_height_(args.config.optional<double>("default_height", 0.55)),
      total_time_s_(args.config.positive("total_time", 600)),
      normalise_diagonals_(args.config.optional<bool>("normalise_diagonals", false)),
      senses_(args, *controller_) {
    args.config.check(max_vel_ >= 0, "max_vel", fmt::format("must be >= 0, found {}", max_vel_));
    const field::vec2 start = read_point(args.config, "initial_position", {0, 0});
    state_.x = start.x;
    state_.y = start.y;
    state_.z = args.config.object("initial_position").optional<double>("z", 0);
}

void virtual_drone::init(context& ctx) {
    controller_->init(ctx);
    senses_.init(ctx, id_);
}

void virtual_drone::step(context& ctx, const tick& t) {
    if (t.seconds() >= total_time_s_) {
        return;
    }
    const field::vec2 seen{state_.x, state_.y};  // where the others see this drone now
    const field::action a = controller_->predict(senses_.observation(seen));
    const field::vec2 d = field::direction(a, normalise_diagonals_);
    state_.x += d.x * max_vel_ * delay_s_;
    state_.y += d.y * max_vel_ * delay_s_;
    state_.z = default_height_;
    state_.action = field::to_string(a);
    senses_.perceive(ctx, {state_.x, state_.y}, seen);
    senses_.publish(ctx, state_);
}

field_environment::field_environment(component_args& args)
    : world_{read_limits(args.config, "space_limit"), {}},
      center_(read_point(args.config, "rotation_center", {0, 0})),
      theta_rad_(args.config.optional<double>("theta", 0) * std::numbers::pi / 180) {
    const json* list = args.config.raw("modulations");
    if (list != nullptr && list->is_object()) {
        // A rule for large arenas: {"uniform": {"count", "x_min", "x_max", "y_min", "y_max", "seed"}}.
        config_reader rule = args.config.object("modulations");
        config_reader area = rule.object("uniform");
        const auto count = area.required<unsigned>("count");
        const double x_min = area.required<double>("x_min");
        const double x_max = area.required<double>("x_max");
        const double y_min = area.required<double>("y_min");
        const double y_max = area.required<double>("y_max");
        area.check(x_min < x_max && y_min < y_max, "x_max", "the area must have x_min < x_max and y_min < y_max");
        std::mt19937_64 rng(area.optional<std::uint64_t>("seed", 0));
        std::uniform_real_distribution<double> x(x_min, x_max);
        std::uniform_real_distribution<double> y(y_min, y_max);
        for (unsigned i = 0; i < count; ++i) {
            const double px = x(rng);
            world_.points_of_interest.push_back({px, y(rng)});
        }
    } else if (list != nullptr) {
        args.config.check(
            list->is_array(), "modulations",
            "expected an array of {x, y} points or {\"uniform\": {count, x_min, x_max, y_min, y_max, seed}}");
        for (std::size_t i = 0; i < list->size(); ++i) {
            config_reader point((*list)[i], args.config.path_of("modulations") + fmt::format("[{}]", i));
            world_.points_of_interest.push_back({point.required<double>("x"), point.required<double>("y")});
            point.finish();
        }
    }
}

void field_environment::step(context& ctx, const tick& t) {
    static_cast<void>(t);
    const double c = std::cos(theta_rad_);
    const double s = std::sin(theta_rad_);
    for (auto& p : world_.points_of_interest) {
        const double dx = p.x - center_.x;
        const double dy = p.y - center_.y;
        p = {center_.x + c * dx - s * dy, center_.y + s * dx + c * dy};
    }
    ctx.comm().publish(world_channel, ctx.id(), world_);
}

void register_classes(registry& r) {
    r.add<virtual_drone>("VirtualDrone2D", "simulated 2D drone that perceives the field-modulation map");
    r.add<field_environment>("FieldModulationEnvironment", "arena walls and rotating points of interest");
}

}  // namespace maf::swarm
