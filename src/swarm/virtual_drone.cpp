#include "swarm/virtual_drone.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "swarm/motion.hpp"
#include "swarm/placement.hpp"
#include "swarm/readers.hpp"

namespace maf::swarm {

namespace {

maf::config_keys drone_keys(bool spatial) {
    maf::config_keys keys{
        required_key<std::string>("agent_id", "the drone's id, unique in the run; with `count` it needs {i}"),
        key_of<double>("max_vel", 0.35, "speed of every move (m/s)"),
        key_of<double>(
            "default_height", 0.55,
            spatial ? "the height it starts at where initial_position has no z (m)" : "the height it flies at (m)"),
        key_of<double>("total_time", 600.0, "it holds its position after this many seconds"),
    };
    const auto motion = motion_keys();
    keys.insert(keys.end(), motion.begin(), motion.end());
    if (spatial) {
        const auto band = altitude_band_keys();
        keys.insert(keys.end(), band.begin(), band.end());
    }
    for (auto part : {placement_keys(), drone_senses::config_keys(spatial)}) {
        keys.insert(keys.end(), part.begin(), part.end());
    }
    return keys;
}

/// Whether `initial_position` gives a height (a point's z, or a rule's "z").
bool start_has_height(config_reader& config) {
    const json* start = config.raw("initial_position");
    return start != nullptr && start->is_object() && start->contains("z");
}

}  // namespace

maf::config_keys virtual_drone::config_keys() {
    return drone_keys(false);
}

maf::config_keys virtual_drone_3d::config_keys() {
    return drone_keys(true);
}

virtual_drone::virtual_drone(component_args& args, const action_table& table)
    : table_(table),
      controller_(args.take_controller<drone_controller>(
          "a drone controller such as HillClimbingController or GoToPointController")),
      id_(args.config.required<std::string>("agent_id")),
      motion_(table, read_motion_limits(args.config, args.config.optional<double>("max_vel", 0.35))),
      default_height_(args.config.optional<double>("default_height", 0.55)),
      total_time_s_(args.config.positive("total_time", 600)),
      senses_(args, *controller_, table) {
    const double max_vel = motion_.limits().max_vel;
    args.config.check(max_vel >= 0, "max_vel", fmt::format("must be >= 0, found {}", max_vel));
    const bool spatial = table.dimensions() == 3;
    const bool has_height = spatial && start_has_height(args.config);
    const position3 start = start_position(args);
    state_.x = start.x;
    state_.y = start.y;
    state_.z = start.z;
    if (spatial) {
        altitude_band_ = read_altitude_band(args.config);
        state_.z = std::clamp(has_height ? start.z : default_height_, altitude_band_.first, altitude_band_.second);
    }
}

void virtual_drone::init(context& ctx) {
    period_s_ = ctx.period_s();
    controller_->init(ctx);
    senses_.init(ctx, id_);
    controller_->observe(senses_.observation({state_.x, state_.y, state_.z}));
}

bool virtual_drone::advance(drone_senses::reads& from, const tick& t) {
    if (t.seconds() >= total_time_s_) {
        return false;
    }
    const vec3 seen{state_.x, state_.y, state_.z};  // where the others see this drone now
    const auto [v, action, off_table] = decide(*controller_, senses_.observation(seen), motion_, period_s_);
    state_.x += v.x * period_s_;
    state_.y += v.y * period_s_;
    state_.action = action;
    state_.velocity = off_table ? std::optional(v) : std::nullopt;
    state_.z = table_.dimensions() == 3
                   ? std::clamp(state_.z + v.z * period_s_, altitude_band_.first, altitude_band_.second)
                   : default_height_;
    senses_.perceive(from, {state_.x, state_.y, state_.z}, seen);
    controller_->observe(senses_.observation({state_.x, state_.y, state_.z}));
    return true;
}

void virtual_drone::step(context& ctx, const tick& t) {
    auto from = drone_senses::read(ctx);
    if (advance(from, t)) {
        senses_.publish(ctx, state_);
    }
}

bool virtual_drone::joins(const component& other) const {
    return typeid(other) == typeid(*this);  // the same drone class, so the same action table
}

void virtual_drone::prefetch(bool near) const noexcept {
    if (near) {
        __builtin_prefetch(controller_.get());
    } else {
        __builtin_prefetch(this);
        __builtin_prefetch(&state_);
        __builtin_prefetch(&motion_);
    }
    senses_.prefetch(near);
}

void virtual_drone::step_block(std::span<component* const> members, std::span<context* const> contexts, context& range,
                               const tick& t) {
    auto from = drone_senses::read(range);
    std::vector<communicator::staged_state> batch;
    batch.reserve(members.size());
    // Each drone is an object of its own on the heap: waiting for memory at each would be most of the step.
    // So the drones a few ahead are fetched while this one steps: their own lines first, then (once those are
    // in) what they point to.
    constexpr std::size_t far = 8;
    constexpr std::size_t near = 4;
    const auto drone = [&](std::size_t i) -> virtual_drone& {
        return static_cast<virtual_drone&>(*members[i]);  // joins() admitted only drones of this class
    };
    for (std::size_t i = 0; i < members.size(); ++i) {
        if (i + far < members.size()) {
            drone(i + far).prefetch(false);
        }
        if (i + near < members.size()) {
            drone(i + near).prefetch(true);
        }
        auto& d = drone(i);
        try {
            if (d.advance(from, t)) {
                batch.push_back(d.senses_.staged(d.state_));
            }
        } catch (const std::exception& e) {
            throw std::runtime_error(fmt::format("{}: {}", contexts[i]->name(), e.what()));
        }
    }
    range.comm().publish_all(batch);
}

}  // namespace maf::swarm
