#include "swarm/reward.hpp"

#include <cmath>
#include <limits>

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

double squared_distance(vec2 a, vec2 b) noexcept {
    const double dx = a.x - b.x;
    const double dy = a.y - b.y;
    return dx * dx + dy * dy;
}

/// The distance from `at` to the nearest point of `points` (indexed by `grid`). Squared distances: std::hypot's
/// care for overflow cost an eighth of a 10,000-drone step.
double nearest_distance(const spatial_grid& grid, std::span<const vec2> points, vec2 at) {
    const auto k = grid.nearest(at);
    return k < 0 ? std::numeric_limits<double>::infinity()
                 : std::sqrt(squared_distance(points[static_cast<std::size_t>(k)], at));
}

}  // namespace

step_rewards reward_step(std::span<const drone_step> drones, std::span<const vec2> points, const limits& arena,
                         const reward_weights& w) {
    step_rewards out;
    out.reward.assign(drones.size(), 0.0);
    out.outside.assign(drones.size(), false);
    std::vector<vec2> after;
    after.reserve(drones.size());
    for (const auto& d : drones) {
        after.push_back(d.after);
    }
    const std::vector<vec2> poi(points.begin(), points.end());
    const spatial_grid poi_grid(poi, 0.5);
    const spatial_grid drone_grid(after, std::max(w.min_distance, 0.1));
    for (std::size_t i = 0; i < drones.size(); ++i) {
        const auto& d = drones[i];
        double r = 0;
        if (!poi.empty()) {
            const double was = nearest_distance(poi_grid, poi, d.before);
            const double is = nearest_distance(poi_grid, poi, d.after);
            r += w.progress * (was - is) - w.distance * is;
        }
        bool crowded = false;
        const double m = w.min_distance;
        drone_grid.query({d.after.x - m, d.after.y - m}, {d.after.x + m, d.after.y + m},
                         [&](std::size_t j, const vec2& p) {
                             crowded = crowded || (j != i && squared_distance(p, d.after) < m * m);
                         });
        if (crowded) {
            r -= w.crowding;
        }
        const bool outside =
            d.after.x < arena.x_min || d.after.x > arena.x_max || d.after.y < arena.y_min || d.after.y > arena.y_max;
        if (outside) {
            r -= w.outside;
        }
        out.reward[i] = r;
        out.outside[i] = outside;
    }
    return out;
}

}  // namespace maf::swarm
