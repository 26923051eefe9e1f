#include "control/controllers.hpp"

#include <cmath>

#include <fmt/format.h>

#include "control/keyboard.hpp"
#include "maf/registry.hpp"
#include "sim/swarm.hpp"

namespace maf::control {

hill_climbing::hill_climbing(config_reader& config) {
    const auto name = config.optional<std::string>("pooling_function", "sum");
    const auto r = field::parse_reward(name);
    config.check(r.has_value(), "pooling_function",
                 fmt::format("expected \"sum\", \"avg\", \"min\" or \"max\", found \"{}\"", name));
    pooling_ = *r;
}

go_to_point::go_to_point(config_reader& config)
    : target_(swarm::read_point(config, "target_position", {0, 0})), tolerance_(config.positive("tolerance", 0.1)) {
    config.check(config.raw("target_position") != nullptr, "target_position", "required key is missing");
}

field::action go_to_point::predict(const drone_observation& o) {
    const double dx = target_.x - o.position.x;
    const double dy = target_.y - o.position.y;
    if (std::abs(dx) < tolerance_ && std::abs(dy) < tolerance_) {
        return field::action::stop;
    }
    if (std::abs(dx) > std::abs(dy)) {
        return dx > 0 ? field::action::front : field::action::back;
    }
    return dy > 0 ? field::action::left : field::action::right;
}

void register_classes(registry& r) {
    r.add<hill_climbing>("HillClimbingController", "climbs the drone's pooled field; STOP when it is flat");
    r.add<go_to_point>("GoToPointController", "heads for target_position along the axis of the larger distance");
    r.add<keyboard>("KeyboardController", "arrow keys and space in the web viewer drive the agent agent_id");
}

}  // namespace maf::control
