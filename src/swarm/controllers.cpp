#include "swarm/controllers.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "swarm/readers.hpp"

namespace maf::swarm {

maf::config_keys hill_climbing::config_keys() {
    return {key_of<std::string>("pooling_function", "sum",
                                "how a pooled cell sums its block of the field: sum, avg, min or max")};
}

hill_climbing::hill_climbing(config_reader& config) {
    const auto name = config.optional<std::string>("pooling_function", "sum");
    const auto r = parse_reward(name);
    config.check(r.has_value(), "pooling_function",
                 fmt::format("expected \"sum\", \"avg\", \"min\" or \"max\", found \"{}\"", name));
    pooling_ = *r;
}

maf::config_keys gradient_climbing::config_keys() {
    return {
        key_of<double>("max_speed", 0.5, "its top speed (m/s; the drone's max_vel clamps it too)"),
        key_of<double>("gain", 8.0, "speed per unit of contrast: max_speed once the slope is 1 / gain of the field"),
    };
}

gradient_climbing::gradient_climbing(config_reader& config)
    : max_speed_(config.optional<double>("max_speed", 0.5)), gain_(config.positive("gain", 8.0)) {
    config.check(std::isfinite(max_speed_) && max_speed_ >= 0, "max_speed",
                 fmt::format("must be >= 0 m/s, found {}", max_speed_));
}

action_id gradient_climbing::predict(const drone_observation& o) {
    // The pooled sums sit at offsets (j - 1, i - 1, l - 1) from the drone, k = 9 l + 3 i + j (docs/perception.md,
    // docs/perception-3d.md); on that symmetric grid the least-squares slope along an axis is the sum of value
    // times offset over the sum of squared offsets (6 in 2D, 18 in 3D).
    const bool spatial = o.pooled.size() == 27;
    vec3 slope{};
    double largest = 0;
    for (std::size_t k = 0; k < o.pooled.size(); ++k) {
        const double p = o.pooled[k];
        const auto j = static_cast<int>(k % 3) - 1;  // the block's offsets along x, y and z
        const auto i = static_cast<int>(k / 3 % 3) - 1;
        const auto l = static_cast<int>(k / 9) - 1;
        slope.x += p * j;
        slope.y += p * i;
        slope.z += spatial ? p * l : 0.0;
        largest = std::max(largest, std::abs(p));
    }
    const double squares = spatial ? 18.0 : 6.0;
    slope = {slope.x / squares, slope.y / squares, slope.z / squares};
    const double size = std::sqrt(slope.x * slope.x + slope.y * slope.y + slope.z * slope.z);
    if (size == 0 || largest == 0) {
        return action_id::velocity({});  // a flat field: hold
    }
    const double speed = max_speed_ * std::min(1.0, gain_ * size / largest);
    return action_id::velocity({slope.x / size * speed, slope.y / size * speed, slope.z / size * speed});
}

maf::config_keys go_to_point::config_keys() {
    return {
        described_key("target_position", "{x, y}", "required", "where to go"),
        key_of<double>("target_position.x", 0.0, "the target's x (m)"),
        key_of<double>("target_position.y", 0.0, "the target's y (m)"),
        key_of<double>("target_position.z", 0.0,
                       "the target's z (m), for 3D drones; without it they keep their height"),
        key_of<double>("tolerance", 0.1, "STOP when nearer than this along every axis (m)"),
    };
}

go_to_point::go_to_point(config_reader& config)
    : has_z_(config.object("target_position").raw("z") != nullptr), tolerance_(config.positive("tolerance", 0.1)) {
    if (config.raw("target_position") == nullptr) {
        config.missing("target_position");
    }
    const vec2 t = read_point(config, "target_position", {0, 0});
    target_ = {t.x, t.y, has_z_ ? config.object("target_position").optional<double>("z", 0.0) : 0.0};
}

action_id go_to_point::predict(const drone_observation& o) {
    // The 2D rule of docs/perception.md, with z as a third axis where both the drone and the target have one.
    const double d[3] = {target_.x - o.position.x, target_.y - o.position.y,
                         has_z_ && o.actions->dimensions() == 3 ? target_.z - o.position.z : 0.0};
    if (std::abs(d[0]) < tolerance_ && std::abs(d[1]) < tolerance_ && std::abs(d[2]) < tolerance_) {
        return action::stop;
    }
    if (std::abs(d[2]) > std::max(std::abs(d[0]), std::abs(d[1]))) {
        const auto k = o.actions->find(d[2] > 0 ? "UP" : "DOWN");
        return action_id::at(*k);  // only a 3D table gives d[2] != 0
    }
    if (std::abs(d[0]) > std::abs(d[1])) {
        return d[0] > 0 ? action::front : action::back;
    }
    return d[1] > 0 ? action::left : action::right;
}

}  // namespace maf::swarm
