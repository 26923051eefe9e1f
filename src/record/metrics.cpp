#include "record/metrics.hpp"

#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <fmt/format.h>

#include "maf/swarm/geometry.hpp"
#include "maf/swarm/spatial_grid.hpp"
#include "record/recording.hpp"

namespace maf::record {

using nlohmann::json;

namespace {

/// The distance from `a` to `b`: in the plane (std::hypot, as maf metrics has always measured it) or in space.
double distance(swarm::vec3 a, swarm::vec3 b, bool spatial) {
    const double dx = a.x - b.x;
    const double dy = a.y - b.y;
    const double dz = a.z - b.z;
    return spatial ? std::sqrt(dx * dx + dy * dy + dz * dz) : std::hypot(dx, dy);
}

/// Positions i and j's distance: in the plane, or in space when they have heights.
double distance_between(std::span<const swarm::vec2> p, std::span<const double> heights, std::size_t i, std::size_t j) {
    const bool spatial = !heights.empty();
    return distance({p[i].x, p[i].y, spatial ? heights[i] : 0.0}, {p[j].x, p[j].y, spatial ? heights[j] : 0.0},
                    spatial);
}

}  // namespace

pair_figures pair_figures_exhaustive(std::span<const swarm::vec2> positions, double threshold,
                                     std::span<const double> heights) {
    pair_figures f;
    for (std::size_t i = 0; i < positions.size(); ++i) {
        for (std::size_t j = i + 1; j < positions.size(); ++j) {
            const double d = distance_between(positions, heights, i, j);
            f.encounters += d < threshold ? 1 : 0;
            if (d < f.min_distance) {
                f = {d, i, j, f.encounters};
            }
        }
    }
    return f;
}

pair_figures pair_figures_of(std::span<const swarm::vec2> positions, double threshold,
                             std::span<const double> heights) {
    pair_figures f;
    const std::vector<swarm::vec2> points(positions.begin(), positions.end());
    const swarm::spatial_grid grid(points, std::max(threshold, 0.05));
    const auto distance = [&](std::size_t i, std::size_t j) { return distance_between(points, heights, i, j); };
    for (std::size_t i = 0; i < points.size(); ++i) {
        const auto& p = points[i];
        grid.query(
            {p.x - threshold, p.y - threshold}, {p.x + threshold, p.y + threshold},
            [&](std::size_t j, const swarm::vec2&) { f.encounters += j > i && distance(i, j) < threshold ? 1 : 0; });
        const auto k = grid.nearest(p, static_cast<std::int64_t>(i));
        if (k < 0) {
            continue;
        }
        auto j = static_cast<std::size_t>(k);
        double d = distance(i, j);
        if (!heights.empty()) {
            // The nearest in space is no farther in the plane than the nearest in the plane is in space.
            const double r = d;
            grid.query({p.x - r, p.y - r}, {p.x + r, p.y + r}, [&](std::size_t m, const swarm::vec2&) {
                if (m == i) {
                    return;
                }
                const double dm = distance(i, m);
                if (dm < d || (dm == d && m < j)) {
                    d = dm;
                    j = m;
                }
            });
        }
        const std::pair<std::size_t, std::size_t> pair{std::min(i, j), std::max(i, j)};
        if (d < f.min_distance || (d == f.min_distance && pair < std::pair(f.first, f.second))) {
            f.min_distance = d;
            f.first = pair.first;
            f.second = pair.second;
        }
    }
    return f;
}

json run_metrics(const std::filesystem::path& run_dir, double close_threshold_m) {
    const recording rec = read_recording(run_dir);
    const auto& limits = rec.limits;
    const auto& heights = rec.floor_and_ceiling;  // a 3D world: heights count
    struct agent_figures {
        double path = 0;
        double poi_distance_sum = 0;
        std::size_t poi_samples = 0;
        std::size_t outside = 0;
        std::optional<swarm::vec3> last;
        double last_t = 0;
        std::optional<swarm::vec3> velocity;  // over the last step
        double speed_sum = 0;
        double speed_squares = 0;
        std::size_t speeds = 0;
        double max_acceleration = 0;
    };
    std::vector<agent_figures> agents(rec.ids.size());  // by index into rec.ids
    double min_distance = std::numeric_limits<double>::infinity();
    double min_time = 0;
    std::pair<std::string, std::string> min_pair;
    std::size_t encounters = 0;
    std::size_t outside_total = 0;
    std::size_t steps = 0;
    std::optional<double> first_t;
    double last_t = 0;
    // The points of interest in force at a frame's time: the latest at or before it.
    points_reader poi_file(rec);
    auto upcoming = poi_file.next();
    std::vector<double> upcoming_z(poi_file.heights().begin(), poi_file.heights().end());
    std::optional<std::vector<swarm::vec2>> poi;
    std::vector<double> poi_z;
    std::optional<swarm::spatial_grid> poi_grid;
    std::vector<swarm::vec2> positions;
    std::vector<double> zs;
    // In a 3D world the nearest point in space, one by one (points of interest are few); in 2D through the grid.
    const auto nearest_poi = [&](swarm::vec3 s) {
        if (!heights) {
            const auto& p = (*poi)[static_cast<std::size_t>(poi_grid->nearest({s.x, s.y}))];
            return distance(s, {p.x, p.y, 0.0}, false);
        }
        double best = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < poi->size(); ++k) {
            const auto& p = (*poi)[k];
            best = std::min(best, distance(s, {p.x, p.y, k < poi_z.size() ? poi_z[k] : 0.0}, true));
        }
        return best;
    };
    for_each_frame(rec, [&](const frame& f) {
        const auto& [t, samples] = f;
        ++steps;
        first_t = first_t.value_or(t);
        last_t = t;
        if (upcoming && upcoming->first <= t) {
            while (upcoming && upcoming->first <= t) {
                poi = std::move(upcoming->second);
                poi_z = std::move(upcoming_z);
                upcoming = poi_file.next();
                upcoming_z.assign(poi_file.heights().begin(), poi_file.heights().end());
            }
            poi_grid.emplace(*poi, 0.5);
        }
        positions.clear();
        zs.clear();
        for (const auto& sample : samples) {
            const swarm::vec3 s{sample.position.x, sample.position.y, heights ? sample.z : 0.0};
            positions.push_back(sample.position);
            zs.push_back(s.z);
            auto& a = agents[sample.agent];
            if (a.last) {
                const double step = distance(*a.last, s, heights.has_value());
                a.path += step;
                if (const double dt = t - a.last_t; dt > 0) {
                    const swarm::vec3 v{(s.x - a.last->x) / dt, (s.y - a.last->y) / dt, (s.z - a.last->z) / dt};
                    a.speed_sum += step / dt;
                    a.speed_squares += step / dt * (step / dt);
                    ++a.speeds;
                    if (a.velocity) {
                        a.max_acceleration = std::max(a.max_acceleration, distance(*a.velocity, v, true) / dt);
                    }
                    a.velocity = v;
                }
            }
            a.last = s;
            a.last_t = t;
            const bool out_of_plane =
                limits && (s.x < limits->x_min || s.x > limits->x_max || s.y < limits->y_min || s.y > limits->y_max);
            if (out_of_plane || (heights && (s.z < (*heights)[0] || s.z > (*heights)[1]))) {
                ++a.outside;
                ++outside_total;
            }
            if (poi && !poi->empty()) {
                a.poi_distance_sum += nearest_poi(s);
                ++a.poi_samples;
            }
        }
        const pair_figures pairs = pair_figures_of(positions, close_threshold_m,
                                                   heights ? std::span<const double>(zs) : std::span<const double>());
        encounters += pairs.encounters;
        if (pairs.min_distance < min_distance) {
            min_distance = pairs.min_distance;
            min_time = t;
            min_pair = {rec.ids[samples[pairs.first].agent], rec.ids[samples[pairs.second].agent]};
        }
    });
    json per_agent = json::object();
    for (std::size_t i = 0; i < agents.size(); ++i) {
        const auto& a = agents[i];
        per_agent[rec.ids[i]] = {
            {"path_length_m", a.path},
            {"mean_distance_to_nearest_poi_m",
             a.poi_samples > 0 ? json(a.poi_distance_sum / static_cast<double>(a.poi_samples)) : json()},
            {"steps_outside_limits", a.outside}};
        if (a.speeds > 0) {  // from the positions, as the path is: what the drone flew, whatever it was told
            const double mean = a.speed_sum / static_cast<double>(a.speeds);
            per_agent[rec.ids[i]]["mean_speed_mps"] = mean;
            per_agent[rec.ids[i]]["speed_spread_mps"] =
                std::sqrt(std::max(0.0, a.speed_squares / static_cast<double>(a.speeds) - mean * mean));
            per_agent[rec.ids[i]]["max_acceleration_mps2"] = a.max_acceleration;
        }
    }
    json out{{"run", run_dir.string()},
             {"agents", agents.size()},
             {"steps", steps},
             {"duration_s", first_t ? last_t - *first_t : 0.0},
             {"close_encounters", {{"threshold_m", close_threshold_m}, {"count", encounters}}},
             {"steps_outside_limits", limits ? json(outside_total) : json()},
             {"per_agent", per_agent}};
    if (std::isfinite(min_distance)) {
        out["min_pairwise_distance"] = {
            {"distance_m", min_distance}, {"time_s", min_time}, {"agents", {min_pair.first, min_pair.second}}};
    } else {
        out["min_pairwise_distance"] = nullptr;
    }
    return out;
}

std::vector<std::pair<std::string, double>> summary_figures(const json& m) {
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    const auto number = [&](const char* pointer) {
        const json::json_pointer p(pointer);
        return m.contains(p) && m.at(p).is_number() ? m.at(p).get<double>() : nan;
    };
    double path = 0;
    double poi = 0;
    std::size_t poi_agents = 0;
    std::size_t agents = 0;
    if (m.contains("per_agent") && m["per_agent"].is_object()) {
        for (const auto& [id, a] : m["per_agent"].items()) {
            ++agents;
            path += a.value("path_length_m", 0.0);
            if (a.contains("mean_distance_to_nearest_poi_m") && a["mean_distance_to_nearest_poi_m"].is_number()) {
                poi += a["mean_distance_to_nearest_poi_m"].get<double>();
                ++poi_agents;
            }
        }
    }
    return {{"min_pair_distance_m", number("/min_pairwise_distance/distance_m")},
            {"close_encounters", number("/close_encounters/count")},
            {"steps_outside_limits", number("/steps_outside_limits")},
            {"mean_distance_to_poi_m", poi_agents > 0 ? poi / static_cast<double>(poi_agents) : nan},
            {"mean_path_length_m", agents > 0 ? path / static_cast<double>(agents) : nan}};
}

}  // namespace maf::record
