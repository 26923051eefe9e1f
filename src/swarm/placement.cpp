#include "swarm/placement.hpp"

#include <cmath>
#include <random>

#include <fmt/format.h>

#include "swarm/readers.hpp"

namespace maf::swarm {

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
    const auto points = args.shared.get<std::vector<vec2>>(fmt::format("swarm.placement {} {}", copy.entry, seed), [&] {
        return std::make_shared<std::vector<vec2>>(uniform_points(area, copy.count, seed));
    });
    const vec2 p = (*points)[copy.index];
    return {p.x, p.y, z};
}

}  // namespace maf::swarm
