#include "swarm/placement.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <random>
#include <unordered_map>

#include <fmt/format.h>

#include "swarm/readers.hpp"

namespace maf::swarm {

namespace {

constexpr double default_separation_m = 0.3;

}  // namespace

std::vector<vec2> uniform_points(const limits& area, std::size_t count, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> x(area.x_min, area.x_max);
    std::uniform_real_distribution<double> y(area.y_min, area.y_max);
    std::vector<vec2> points;
    points.reserve(count);
    for (std::size_t i = 0; i < count; ++i) {
        const double px = x(rng);
        points.push_back({px, y(rng)});
    }
    return points;
}

std::size_t max_packed(const limits& area, double min_separation) {
    if (min_separation <= 0) {
        return std::numeric_limits<std::size_t>::max();
    }
    const double r = min_separation / 2;
    const double grown = (area.x_max - area.x_min + min_separation) * (area.y_max - area.y_min + min_separation);
    const double hexagonal_density = std::numbers::pi / (2 * std::sqrt(3.0));
    return static_cast<std::size_t>(hexagonal_density * grown / (std::numbers::pi * r * r));
}

std::vector<vec2> separated_points(const limits& area, std::size_t count, std::uint64_t seed, double min_separation) {
    if (min_separation <= 0) {
        return uniform_points(area, count, seed);
    }
    std::vector<vec2> points;
    if (count > max_packed(area, min_separation)) {
        return points;
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> x(area.x_min, area.x_max);
    std::uniform_real_distribution<double> y(area.y_min, area.y_max);
    // Cells as wide as the separation: a point's conflicts are in its own cell and the eight around it.
    const auto cell_of = [&](double v, double from) { return static_cast<std::int64_t>((v - from) / min_separation); };
    const auto key = [](std::int64_t cx, std::int64_t cy) {
        return (static_cast<std::uint64_t>(cx) << 32U) ^ static_cast<std::uint32_t>(cy);
    };
    std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells;
    const double min_sq = min_separation * min_separation;
    const auto clear = [&](vec2 p, std::int64_t cx, std::int64_t cy) {
        for (std::int64_t i = cx - 1; i <= cx + 1; ++i) {
            for (std::int64_t j = cy - 1; j <= cy + 1; ++j) {
                const auto found = cells.find(key(i, j));
                if (found == cells.end()) {
                    continue;
                }
                for (const auto k : found->second) {
                    const double dx = points[k].x - p.x;
                    const double dy = points[k].y - p.y;
                    if (dx * dx + dy * dy < min_sq) {
                        return false;
                    }
                }
            }
        }
        return true;
    };
    points.reserve(count);
    constexpr int refusals_in_a_row = 1000;
    for (int refused = 0; points.size() < count && refused < refusals_in_a_row;) {
        const double px = x(rng);
        const vec2 p{px, y(rng)};
        const auto cx = cell_of(p.x, area.x_min);
        const auto cy = cell_of(p.y, area.y_min);
        if (!clear(p, cx, cy)) {
            ++refused;
            continue;
        }
        refused = 0;
        cells[key(cx, cy)].push_back(static_cast<std::uint32_t>(points.size()));
        points.push_back(p);
    }
    return points;
}

namespace {

vec2 grid_point(const limits& area, std::size_t index, std::size_t count) {
    const double w = area.x_max - area.x_min;
    const double h = area.y_max - area.y_min;
    const auto cols = static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(count) * w / h)));
    const std::size_t rows = (count + cols - 1) / cols;
    const std::size_t column = index % cols;
    const std::size_t row = index / cols;
    return {area.x_min + (static_cast<double>(column) + 0.5) * w / static_cast<double>(cols),
            area.y_min + (static_cast<double>(row) + 0.5) * h / static_cast<double>(rows)};
}

}  // namespace

config_keys placement_keys() {
    config_keys keys{
        described_key("initial_position", "an object", "the origin",
                      "{x, y, z}, or a rule over the entry's copies: {\"grid\": area, z} or {\"uniform\": area, z}"),
        key_of<double>("initial_position.x", 0.0, "start x (m)"),
        key_of<double>("initial_position.y", 0.0, "start y (m)"),
        key_of<double>("initial_position.z", 0.0, "start height (m)"),
    };
    const auto area = [&](const char* rule) {
        for (const char* side : {"x_min", "x_max", "y_min", "y_max"}) {
            keys.push_back(required_key<double>(fmt::format("initial_position.{}.{}", rule, side),
                                                fmt::format("{} of the rule's area (m)", side)));
        }
    };
    keys.push_back(described_key("initial_position.grid", "{x_min, x_max, y_min, y_max}", "none",
                                 "the copies on near-square cells over the area, row by row"));
    area("grid");
    keys.push_back(described_key("initial_position.uniform", "{x_min, x_max, y_min, y_max, seed, min_separation}",
                                 "none", "the copies drawn uniformly over the area, at least min_separation apart"));
    area("uniform");
    keys.push_back(
        described_key("initial_position.uniform.seed", "a non-negative integer", "the run's seed", "seed of the draw"));
    keys.push_back(
        key_of<double>("initial_position.uniform.min_separation", default_separation_m,
                       "least distance between two copies' starts (m; the paper's collision distance); 0: none"));
    return keys;
}

position3 start_position(component_args& args) {
    config_reader start = args.config.object("initial_position");
    const double z = start.optional<double>("z", 0);
    const bool grid = start.raw("grid") != nullptr;
    if (!grid && start.raw("uniform") == nullptr) {
        return {start.optional<double>("x", 0), start.optional<double>("y", 0), z};
    }
    config_reader area_config = start.object(grid ? "grid" : "uniform");
    const limits area = read_rect(area_config);
    const copy_info& copy = args.copy;
    if (grid) {
        const vec2 p = grid_point(area, copy.index, copy.count);
        return {p.x, p.y, z};
    }
    const auto seed = area_config.optional<std::uint64_t>("seed", args.run_seed);
    const double separation = area_config.optional<double>("min_separation", default_separation_m);
    area_config.check(std::isfinite(separation) && separation >= 0, "min_separation",
                      fmt::format("must be a distance >= 0 (m), found {}", separation));
    const auto points = args.shared.get<std::vector<vec2>>(
        fmt::format("swarm.placement {} {} {}", copy.entry, seed, separation),
        [&] { return std::make_shared<std::vector<vec2>>(separated_points(area, copy.count, seed, separation)); });
    if (points->size() < copy.count) {
        const std::size_t fit = max_packed(area, separation);
        throw config_error(
            area_config.path_of("min_separation"),
            copy.count > fit
                ? fmt::format("{} drones cannot start {} m apart in this area: at most about {} fit even packed "
                              "densely; lower min_separation, enlarge the area or use a grid",
                              copy.count, separation, fit)
                : fmt::format("random placement fitted only {} of {} drones {} m apart in this area (it fills about "
                              "half of the densest packing, {}); lower min_separation, enlarge the area or use a grid",
                              points->size(), copy.count, separation, fit));
    }
    const vec2 p = (*points)[copy.index];
    return {p.x, p.y, z};
}

}  // namespace maf::swarm
