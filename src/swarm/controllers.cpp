#include "swarm/controllers.hpp"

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

maf::config_keys go_to_point::config_keys() {
    return {
        described_key("target_position", "{x, y}", "required", "where to go"),
        key_of<double>("target_position.x", 0.0, "the target's x (m)"),
        key_of<double>("target_position.y", 0.0, "the target's y (m)"),
        key_of<double>("tolerance", 0.1, "STOP when nearer than this along both axes (m)"),
    };
}

go_to_point::go_to_point(config_reader& config)
    : target_(read_point(config, "target_position", {0, 0})), tolerance_(config.positive("tolerance", 0.1)) {
    if (config.raw("target_position") == nullptr) {
        config.missing("target_position");
    }
}

action go_to_point::predict(const drone_observation& o) {
    const double dx = target_.x - o.position.x;
    const double dy = target_.y - o.position.y;
    if (std::abs(dx) < tolerance_ && std::abs(dy) < tolerance_) {
        return action::stop;
    }
    if (std::abs(dx) > std::abs(dy)) {
        return dx > 0 ? action::front : action::back;
    }
    return dy > 0 ? action::left : action::right;
}

}  // namespace maf::swarm
