#include "swarm/reward.hpp"

#include <cmath>
#include <limits>
#include <optional>

#include <fmt/format.h>

#include "maf/swarm/spatial_grid.hpp"

namespace maf::swarm {

reward_weights read_reward_weights(config_reader& config) {
    reward_weights w;
    const auto weight = [&](std::string_view key, double fallback) {
        const double v = config.optional<double>(key, fallback);
        config.check(std::isfinite(v) && v >= 0, key, fmt::format("must be a finite number >= 0, found {}", v));
        return v;
    };
    w.progress = weight("progress", w.progress);
    w.distance = weight("distance", w.distance);
    w.crowding = weight("crowding", w.crowding);
    w.outside = weight("outside", w.outside);
    w.min_distance = config.positive("min_distance", w.min_distance);
    return w;
}

namespace {

/// Squared distances (std::hypot's care for overflow cost an eighth of a 10,000-drone step), in the plane unless
/// heights count.
double squared_distance(vec3 a, vec3 b, bool spatial) noexcept {
    const double dx = a.x - b.x;
    const double dy = a.y - b.y;
    const double dz = a.z - b.z;
    return spatial ? dx * dx + dy * dy + dz * dz : dx * dx + dy * dy;
}

vec2 planar(vec3 p) noexcept {
    return {p.x, p.y};
}

/// The points of interest, searched for the nearest to a drone: by a grid in 2D, one by one in 3D.
class nearest_point {
public:
    explicit nearest_point(const reward_world& w) : world_(w) {
        if (!w.spatial) {
            std::vector<vec2> flat;
            flat.reserve(w.points.size());
            for (const auto& p : w.points) {
                flat.push_back(planar(p));
            }
            grid_.emplace(flat, 0.5);
        }
    }
    [[nodiscard]] double distance(vec3 at) const {
        if (grid_) {
            const auto k = grid_->nearest(planar(at));
            return k < 0 ? std::numeric_limits<double>::infinity()
                         : std::sqrt(squared_distance(world_.points[static_cast<std::size_t>(k)], at, false));
        }
        double best = std::numeric_limits<double>::infinity();
        for (const auto& p : world_.points) {
            best = std::min(best, squared_distance(p, at, true));
        }
        return std::sqrt(best);
    }

private:
    const reward_world& world_;
    std::optional<spatial_grid> grid_;
};

bool outside(vec3 p, const reward_world& w) noexcept {
    const auto& a = w.arena;
    return p.x < a.x_min || p.x > a.x_max || p.y < a.y_min || p.y > a.y_max ||
           (w.spatial && (p.z < a.z_min || p.z > a.z_max));
}

}  // namespace

step_rewards reward_step(std::span<const drone_step> drones, const reward_world& world, const reward_weights& w) {
    step_rewards out;
    out.reward.assign(drones.size(), 0.0);
    out.outside.assign(drones.size(), false);
    std::vector<vec2> after;
    after.reserve(drones.size());
    for (const auto& d : drones) {
        after.push_back(planar(d.after));
    }
    const nearest_point poi(world);
    const spatial_grid drone_grid(after, std::max(w.min_distance, 0.1));
    for (std::size_t i = 0; i < drones.size(); ++i) {
        const auto& d = drones[i];
        double r = 0;
        if (!world.points.empty()) {
            const double was = poi.distance(d.before);
            const double is = poi.distance(d.after);
            r += w.progress * (was - is) - w.distance * is;
        }
        bool crowded = false;
        const double m = w.min_distance;
        // The grid finds the neighbours within m in x and y; their heights decide in 3D.
        drone_grid.query(
            {d.after.x - m, d.after.y - m}, {d.after.x + m, d.after.y + m}, [&](std::size_t j, const vec2&) {
                crowded = crowded || (j != i && squared_distance(drones[j].after, d.after, world.spatial) < m * m);
            });
        if (crowded) {
            r -= w.crowding;
        }
        const bool left = outside(d.after, world);
        if (left) {
            r -= w.outside;
        }
        out.reward[i] = r;
        out.outside[i] = left;
    }
    return out;
}

}  // namespace maf::swarm
