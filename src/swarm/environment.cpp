#include "swarm/environment.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "swarm/placement.hpp"
#include "swarm/readers.hpp"

namespace maf::swarm {

maf::config_keys field_environment::config_keys() {
    const limits walls;
    maf::config_keys keys{
        described_key("space_limit", "{x_min, x_max, y_min, y_max}", "the paper's arena", "the arena's walls (m)"),
        key_of<double>("space_limit.x_min", walls.x_min, "the wall at the smallest x"),
        key_of<double>("space_limit.x_max", walls.x_max, "the wall at the largest x"),
        key_of<double>("space_limit.y_min", walls.y_min, "the wall at the smallest y"),
        key_of<double>("space_limit.y_max", walls.y_max, "the wall at the largest y"),
        described_key("modulations", "an array of {x, y}, or {\"uniform\": {...}}", "none", "the points of interest"),
        described_key("modulations.uniform", "{count, x_min, x_max, y_min, y_max, seed}", "none",
                      "count points drawn uniformly over the area"),
        required_key<unsigned>("modulations.uniform.count", "how many points of interest"),
        key_of<std::uint64_t>("modulations.uniform.seed", 0, "seed of the draw"),
        described_key("rotation_center", "{x, y}", "{0, 0}", "the points of interest turn around this point"),
        key_of<double>("rotation_center.x", 0.0, "its x (m)"),
        key_of<double>("rotation_center.y", 0.0, "its y (m)"),
        key_of<double>("theta", 0.0, "degrees the points turn each step, counter-clockwise"),
    };
    for (const char* side : {"x_min", "x_max", "y_min", "y_max"}) {
        keys.push_back(
            required_key<double>(fmt::format("modulations.uniform.{}", side), fmt::format("{} of the area (m)", side)));
    }
    return keys;
}

field_environment::field_environment(component_args& args)
    : world_{read_rect(args.config.object("space_limit"), limits{}), {}},
      center_(read_point(args.config, "rotation_center", {0, 0})),
      theta_rad_(args.config.optional<double>("theta", 0) * std::numbers::pi / 180) {
    const json* list = args.config.raw("modulations");
    if (list != nullptr && list->is_object()) {
        // A rule for large arenas: {"uniform": {"count", "x_min", "x_max", "y_min", "y_max", "seed"}}.
        config_reader rule = args.config.object("modulations");
        config_reader area = rule.object("uniform");
        const auto count = area.required<unsigned>("count");
        world_.points_of_interest = uniform_points(read_rect(area), count, area.optional<std::uint64_t>("seed", 0));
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

}  // namespace maf::swarm
