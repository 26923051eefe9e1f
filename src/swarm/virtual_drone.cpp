#include "swarm/virtual_drone.hpp"

#include <fmt/format.h>

#include "swarm/placement.hpp"

namespace maf::swarm {

maf::config_keys virtual_drone::config_keys() {
    maf::config_keys keys{
        required_key<std::string>("agent_id", "the drone's id, unique in the run; with `count` it needs {i}"),
        key_of<double>("max_vel", 0.35, "speed of every move (m/s)"),
        key_of<double>("default_height", 0.55, "the height it flies at (m)"),
        key_of<double>("total_time", 600.0, "it holds its position after this many seconds"),
        key_of<bool>("normalise_diagonals", false, "diagonal moves at max_vel (false: sqrt(2) faster, as the paper's)"),
    };
    for (auto part : {placement_keys(), drone_senses::config_keys()}) {
        keys.insert(keys.end(), part.begin(), part.end());
    }
    return keys;
}

virtual_drone::virtual_drone(component_args& args)
    : controller_(args.take_controller<drone_controller>(
          "a drone controller such as HillClimbingController or GoToPointController")),
      id_(args.config.required<std::string>("agent_id")),
      max_vel_(args.config.optional<double>("max_vel", 0.35)),
      default_height_(args.config.optional<double>("default_height", 0.55)),
      total_time_s_(args.config.positive("total_time", 600)),
      normalise_diagonals_(args.config.optional<bool>("normalise_diagonals", false)),
      senses_(args, *controller_) {
    args.config.check(max_vel_ >= 0, "max_vel", fmt::format("must be >= 0, found {}", max_vel_));
    const position3 start = start_position(args);
    state_.x = start.x;
    state_.y = start.y;
    state_.z = start.z;
}

void virtual_drone::init(context& ctx) {
    period_s_ = ctx.period_s();
    controller_->init(ctx);
    senses_.init(ctx, id_);
    controller_->observe(senses_.observation({state_.x, state_.y}));
}

void virtual_drone::step(context& ctx, const tick& t) {
    if (t.seconds() >= total_time_s_) {
        return;
    }
    const vec2 seen{state_.x, state_.y};  // where the others see this drone now
    const action a = controller_->predict(senses_.observation(seen));
    const vec2 d = direction(a, normalise_diagonals_);
    state_.x += d.x * max_vel_ * period_s_;
    state_.y += d.y * max_vel_ * period_s_;
    state_.z = default_height_;
    state_.action = to_string(a);
    senses_.perceive(ctx, {state_.x, state_.y}, seen);
    controller_->observe(senses_.observation({state_.x, state_.y}));
    senses_.publish(ctx, state_);
}

}  // namespace maf::swarm
