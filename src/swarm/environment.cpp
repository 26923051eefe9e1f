#include "swarm/environment.hpp"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "swarm/placement.hpp"
#include "swarm/readers.hpp"

namespace maf::swarm {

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
