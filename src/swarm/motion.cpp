#include "swarm/motion.hpp"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace maf::swarm {

namespace {

double norm(vec3 v) noexcept {
    return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
}

vec3 scaled(vec3 v, double f) noexcept {
    return {v.x * f, v.y * f, v.z * f};
}

}  // namespace

maf::config_keys motion_keys() {
    return {
        key_of<double>("max_accel", 0.0,
                       "the most its velocity changes per second (m/s^2), for every kind of action; 0: at once"),
        key_of<bool>("normalise_diagonals", false, "diagonal moves at max_vel (false: sqrt(2) faster, as the paper's)"),
    };
}

motion_limits read_motion_limits(config_reader& config, double max_vel) {
    motion_limits m;
    m.max_vel = max_vel;
    m.max_accel = config.optional<double>("max_accel", 0.0);
    config.check(std::isfinite(m.max_accel) && m.max_accel >= 0, "max_accel",
                 fmt::format("must be >= 0 m/s^2 (0: no limit), found {}", m.max_accel));
    m.normalise_diagonals = config.optional<bool>("normalise_diagonals", false);
    return m;
}

std::size_t nearest_action(const action_table& table, vec3 v) noexcept {
    const double speed = norm(v);
    if (speed < 1e-3) {
        return table.stop();
    }
    std::size_t best = table.stop();
    double best_cos = -2;
    for (std::size_t k = 0; k < table.size(); ++k) {
        const vec3 d = table.velocity(k, 1.0, true);
        const double length = norm(d);
        if (length == 0) {
            continue;
        }
        const double c = (d.x * v.x + d.y * v.y + d.z * v.z) / (length * speed);
        if (c > best_cos) {
            best_cos = c;
            best = k;
        }
    }
    return best;
}

motion_step drone_motion::next(const action_id& a, double dt) {
    const action_table& table = *table_;
    const bool spatial = table.dimensions() == 3;
    vec3 target;
    std::size_t k = 0;
    if (a.continuous()) {
        target = a.commanded();
        if (!std::isfinite(target.x) || !std::isfinite(target.y) || !std::isfinite(target.z)) {
            throw std::runtime_error(
                fmt::format("the controller asked for the velocity ({}, {}, {}), which is not finite", target.x,
                            target.y, target.z));
        }
        if (!spatial) {
            target.z = 0;
        }
        if (const double speed = norm(target); speed > limits_.max_vel) {
            target = scaled(target, limits_.max_vel / speed);
        }
    } else {
        k = a.in(table);
        if (k >= table.size()) {
            throw std::runtime_error(
                fmt::format("the controller chose action {}, but this drone has {} actions (0 to {})", k, table.size(),
                            table.size() - 1));
        }
        target = table.velocity(k, limits_.max_vel, limits_.normalise_diagonals);
    }
    bool limited = false;
    if (limits_.max_accel > 0) {
        const vec3 change{target.x - velocity_.x, target.y - velocity_.y, target.z - velocity_.z};
        const double most = limits_.max_accel * dt;
        if (const double size = norm(change); size > most) {
            target = {velocity_.x + change.x * most / size, velocity_.y + change.y * most / size,
                      velocity_.z + change.z * most / size};
            limited = true;
        }
    }
    velocity_ = target;
    // A table action keeps its name (the records of the paper's drones stay as they were); a velocity is named
    // by its nearest direction.
    return {target, table[a.continuous() ? nearest_action(table, target) : k].name, a.continuous() || limited};
}

motion_step decide(drone_controller& controller, const drone_observation& o, drone_motion& motion, double dt) {
    return motion.next(controller.predict(o), dt);
}

}  // namespace maf::swarm
