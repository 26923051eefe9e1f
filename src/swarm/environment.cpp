#include "swarm/environment.hpp"

#include <algorithm>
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
        key_of<double>("space_limit.z_min", box{}.z_min, "the floor (m); a space_limit with z makes the world 3D"),
        key_of<double>("space_limit.z_max", box{}.z_max, "the ceiling (m)"),
        key_of<double>("rotation_center.z", 0.0, "its z (m), in a 3D world"),
        described_key("rotation_axis", "{x, y, z}", "{0, 0, 1}", "in a 3D world, the points turn about this axis"),
        key_of<double>("rotation_axis.x", 0.0, "its x"),
        key_of<double>("rotation_axis.y", 0.0, "its y"),
        key_of<double>("rotation_axis.z", 1.0, "its z"),
        key_of<double>("modulations.uniform.z_min", box{}.z_min, "in a 3D world, the lowest point (m)"),
        key_of<double>("modulations.uniform.z_max", box{}.z_max, "in a 3D world, the highest point (m)"),
    };
    for (const char* side : {"x_min", "x_max", "y_min", "y_max"}) {
        keys.push_back(
            required_key<double>(fmt::format("modulations.uniform.{}", side), fmt::format("{} of the area (m)", side)));
    }
    return keys;
}

namespace {

/// A world is 3D when its space_limit has a floor or a ceiling, or a point of interest a height.
bool is_spatial(config_reader& config) {
    const json* limit = config.raw("space_limit");
    const json* list = config.raw("modulations");
    const auto has = [](const json* object, const char* key) {
        return object != nullptr && object->is_object() && object->contains(key);
    };
    bool points_z = list != nullptr && list->is_array() &&
                    std::any_of(list->begin(), list->end(), [&](const json& p) { return has(&p, "z"); });
    if (list != nullptr && list->is_object() && list->contains("uniform")) {
        points_z = has(&list->at("uniform"), "z_min") || has(&list->at("uniform"), "z_max");
    }
    return has(limit, "z_min") || has(limit, "z_max") || points_z;
}

/// `v` turned by `angle` about the unit `axis` (Rodrigues' formula).
vec3 rotated(const vec3& v, const vec3& axis, double angle) {
    const double c = std::cos(angle);
    const double s = std::sin(angle);
    const double dot = axis.x * v.x + axis.y * v.y + axis.z * v.z;
    const vec3 cross{axis.y * v.z - axis.z * v.y, axis.z * v.x - axis.x * v.z, axis.x * v.y - axis.y * v.x};
    return {v.x * c + cross.x * s + axis.x * dot * (1 - c), v.y * c + cross.y * s + axis.y * dot * (1 - c),
            v.z * c + cross.z * s + axis.z * dot * (1 - c)};
}

}  // namespace

field_environment::field_environment(component_args& args)
    : world_{read_rect(args.config.object("space_limit"), limits{}), {}, std::nullopt},
      center_(read_point(args.config, "rotation_center", {0, 0})),
      theta_rad_(args.config.optional<double>("theta", 0) * std::numbers::pi / 180) {
    const bool spatial = is_spatial(args.config);
    std::vector<double> heights;
    const json* list = args.config.raw("modulations");
    if (list != nullptr && list->is_object()) {
        // A rule for large arenas: {"uniform": {"count", "x_min", "x_max", "y_min", "y_max", "seed"}} (and
        // z_min, z_max in 3D).
        config_reader rule = args.config.object("modulations");
        config_reader area = rule.object("uniform");
        const auto count = area.required<unsigned>("count");
        const auto seed = area.optional<std::uint64_t>("seed", 0);
        world_.points_of_interest = uniform_points(read_rect(area), count, seed);
        if (spatial) {
            const double lo = area.optional<double>("z_min", box{}.z_min);
            const double hi = area.optional<double>("z_max", box{}.z_max);
            area.check(lo <= hi, "z_max", fmt::format("must be at least z_min ({}), found {}", lo, hi));
            // The heights from a stream of their own, so that the same seed spreads x and y as in 2D.
            for (const auto& p : uniform_points({lo, hi, 0, 1}, count, seed ^ 0x9e3779b97f4a7c15ULL)) {
                heights.push_back(p.x);
            }
        }
    } else if (list != nullptr) {
        args.config.check(
            list->is_array(), "modulations",
            "expected an array of {x, y} points or {\"uniform\": {count, x_min, x_max, y_min, y_max, seed}}");
        for (std::size_t i = 0; i < list->size(); ++i) {
            config_reader point((*list)[i], args.config.path_of("modulations") + fmt::format("[{}]", i));
            world_.points_of_interest.push_back({point.required<double>("x"), point.required<double>("y")});
            if (spatial) {  // a 3D world's points each say their height
                heights.push_back(point.required<double>("z"));
            }
            point.finish();
        }
    }
    if (spatial) {
        const box walls = read_box(args.config.object("space_limit"), box{});
        world_.heights = world_heights{walls.z_min, walls.z_max, std::move(heights)};
        center_z_ = args.config.object("rotation_center").optional<double>("z", 0.0);
        const vec3 axis = read_xyz_object(args.config, "rotation_axis", {0, 0, 1});
        const double norm = std::sqrt(axis.x * axis.x + axis.y * axis.y + axis.z * axis.z);
        args.config.check(norm > 0, "rotation_axis", "must not be the zero vector");
        axis_ = {axis.x / norm, axis.y / norm, axis.z / norm};
    }
}

void field_environment::step(context& ctx, const tick& t) {
    static_cast<void>(t);
    if (world_.heights) {
        auto& zs = world_.heights->points_z;
        for (std::size_t k = 0; k < world_.points_of_interest.size(); ++k) {
            auto& p = world_.points_of_interest[k];
            const vec3 r = rotated({p.x - center_.x, p.y - center_.y, zs[k] - center_z_}, axis_, theta_rad_);
            p = {center_.x + r.x, center_.y + r.y};
            zs[k] = center_z_ + r.z;
        }
        ctx.comm().publish(world_channel, ctx.id(), world_);
        return;
    }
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
