#include "crazyflie/pilot.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace maf::crazyflie {

namespace {

using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;

constexpr double climb_rate = 0.2;       // m/s, up and down, as the reference's motion commander
constexpr double landed_height = 0.05;   // below this a landing cuts the motors
constexpr double down_height = 0.02;     // the drone reports it is down
constexpr double yaw_rate_limit = 5;     // deg/s toward +-180, as the reference
constexpr double band_approach_s = 0.5;  // a 3D drone's vz at most (distance to its band's edge) / this
constexpr auto link_patience = 1000ms;   // no packet for this long: the link has degraded
constexpr auto gap_noted = 500ms;        // a silence the log mentions: by then the firmware levels the drone out
constexpr auto motors_off_for = 1s;      // the stop setpoint is resent until the drone is down, this long at most
// The high-level commander's take-offs and landings: on average 0.5 m/s, as cflib's and Crazyswarm's examples
// (takeoff(1.0, 2.0)); its polynomial peaks at 35/16 of that midway and starts slowly (2 cm of 0.55 m takes 0.2 s).
constexpr double high_level_rate = 0.5;
constexpr double high_level_slack_m = 0.1;  // a landing by the high-level commander ends this close to its height

clock_type::time_point after(clock_type::time_point t, double s) {
    return t + std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(s));
}

long long ms(clock_type::duration d) {
    return std::chrono::duration_cast<std::chrono::milliseconds>(d).count();
}

}  // namespace

void estimate_watch::add(const std::array<double, 3>& variances, std::uint8_t lighthouse_status) {
    samples_.push_back({variances, lighthouse_status});
    if (samples_.size() > variance_samples) {
        samples_.pop_front();
    }
}

std::string estimate_watch::problem() const {
    const auto too_few = [&] {
        return fmt::format("{} of {} variance samples so far", samples_.size(), variance_samples);
    };
    if (samples_.empty()) {
        return too_few();
    }
    // What the newest sample says first: it names a missing fix however few samples there are.
    const sample& last = samples_.back();
    if (lighthouse_ && last.lighthouse_status != lighthouse_to_estimator) {
        return fmt::format("lighthouse.status is {} ({}, not {}: sweeps sent to the estimator)", last.lighthouse_status,
                           last.lighthouse_status == 0
                               ? "no base station received"
                               : "base stations received, their geometry or calibration missing",
                           lighthouse_to_estimator);
    }
    constexpr const char* names[] = {"kalman.varPX", "kalman.varPY", "kalman.varPZ"};
    for (std::size_t axis = 0; axis < 3; ++axis) {
        if (const double v = last.variances[axis]; v >= kalman_variance_ceiling) {
            return fmt::format("{} is {:g}, the filter's ceiling: no position measurement reaches the estimator",
                               names[axis], v);
        } else if (!(v <= max_variance_)) {
            return fmt::format("{} is {:g}, above max_position_variance {:g} m^2", names[axis], v, max_variance_);
        }
    }
    if (samples_.size() < variance_samples) {
        return too_few();
    }
    for (std::size_t axis = 0; axis < 3; ++axis) {
        const auto [lo, hi] = std::minmax_element(samples_.begin(), samples_.end(), [&](const auto& a, const auto& b) {
            return a.variances[axis] < b.variances[axis];
        });
        if (const double moved = hi->variances[axis] - lo->variances[axis]; !(moved < settled_spread)) {
            return fmt::format("{} moved by {:g} over the last {} samples (settled: less than {:g})", names[axis],
                               moved, variance_samples, settled_spread);
        }
    }
    return {};
}

double high_level_duration_s(const pilot_settings& s) noexcept {
    return std::max(1.0, s.default_height / high_level_rate);
}

void pilot_machine::start(clock_type::time_point now, bool variances_logged) {
    variances_logged_ = variances_logged;
    take_off_at_ = after(now, variances_logged ? s_.kalman_settle_s : std::max(s_.kalman_settle_s, 2.0));
    give_up_at_ = after(now, s_.estimate_timeout_s);
}

bool pilot_machine::take_off(clock_type::time_point now) {
    if (phase_ != flight_phase::ready || stay_down_) {
        return false;
    }
    phase_ = flight_phase::taking_off;
    high_level_until_ = after(now, high_level_duration_s(s_));
    high_level_to_send_ = true;
    return true;
}

bool pilot_machine::land(std::optional<clock_type::time_point> high_level_from) {
    stay_down_ = true;
    if (phase_ == flight_phase::taking_off || phase_ == flight_phase::flying) {
        phase_ = flight_phase::landing;
        high_level_until_.reset();
        if (high_level_from) {
            high_level_until_ = after(*high_level_from, high_level_duration_s(s_));
        }
        high_level_to_send_ = high_level_from.has_value();
        return true;
    }
    return false;  // on the ground: the next tick ends the flight (and disarms an armed drone)
}

void pilot_machine::land_by_setpoints() {
    phase_ = flight_phase::landing;
    high_level_until_.reset();  // a low-level setpoint outranks the high-level commander and stops its planner
    high_level_to_send_ = false;
}

bool pilot_machine::high_level_order(clock_type::time_point now, const telemetry& t, pilot_order& out) {
    z_target_ = t.z;  // where setpoints take over, should they
    if (high_level_to_send_) {
        high_level_to_send_ = false;
        out.what = phase_ == flight_phase::taking_off ? pilot_order::kind::take_off : pilot_order::kind::land;
        return true;
    }
    if (now < *high_level_until_) {
        // The commander flies it: no setpoint, which would outrank it. A lost notify_setpoint_stop would leave
        // the last setpoint in charge, so it goes again each tick of a landing.
        out.what = phase_ == flight_phase::landing ? pilot_order::kind::hand_over : pilot_order::kind::nothing;
        return true;
    }
    high_level_until_.reset();
    if (phase_ == flight_phase::taking_off && t.z >= s_.default_height / 2) {
        phase_ = flight_phase::flying;
        z_target_ = s_.default_height;
    } else if (phase_ == flight_phase::landing && t.z <= landing_height + high_level_slack_m) {
        phase_ = flight_phase::landed;
        landed_at_ = now;
        out.what = pilot_order::kind::motors_off;
        return true;
    } else {
        out.notes.emplace_back(spdlog::level::warn,
                               fmt::format("drone {}: at {:.2f} m after the high-level {}: going on by setpoints",
                                           s_.uri, t.z, phase_ == flight_phase::taking_off ? "take-off" : "landing"));
    }
    return false;
}

void pilot_machine::land_if_unsafe(const telemetry& t, pilot_order& out) {
    if (t.power_state == power_low) {
        out.safety.push_back(fmt::format("drone {}: battery low (pm.state {}, {:.2f} V): landing", s_.uri, power_low,
                                         t.battery_v.value_or(NAN)));
        land_by_setpoints();
    } else if (const auto& band = s_.altitude_band;
               band && phase_ == flight_phase::flying && t.z > band->second + s_.geofence_margin_m) {
        out.safety.push_back(
            fmt::format("drone {}: its estimate's height {:.2f} m is above its altitude band (up to "
                        "{} m) by more than geofence_margin_m {} m: landing",
                        s_.uri, t.z, band->second, s_.geofence_margin_m));
        land_by_setpoints();
    } else if (const auto& g = s_.geofence;
               g && (t.x < g->x_min - s_.geofence_margin_m || t.x > g->x_max + s_.geofence_margin_m ||
                     t.y < g->y_min - s_.geofence_margin_m || t.y > g->y_max + s_.geofence_margin_m)) {
        out.safety.push_back(
            fmt::format("drone {}: its estimate ({:.2f}, {:.2f}) left the arena (x {} to {}, y {} "
                        "to {}) by more than geofence_margin_m {} m: landing",
                        s_.uri, t.x, t.y, g->x_min, g->x_max, g->y_min, g->y_max, s_.geofence_margin_m));
        land_by_setpoints();
    }
}

pilot_order pilot_machine::tick(clock_type::time_point now, const telemetry& t) {
    pilot_order out;
    if (phase_ == flight_phase::grounded) {
        if (stay_down_) {
            out.what = pilot_order::kind::never_flew;
            return out;
        }
        if (now < take_off_at_ || (variances_logged_ && !t.estimate_problem.empty())) {
            if (now > give_up_at_) {
                throw std::runtime_error(fmt::format(
                    "drone {}: the position estimate did not settle within {} s ({}): check the positioning system "
                    "(the Lighthouse base stations and deck); not taking off",
                    s_.uri, s_.estimate_timeout_s, t.estimate_problem));
            }
            return out;
        }
        if (t.battery_v && *t.battery_v < s_.takeoff_battery_v) {
            throw std::runtime_error(fmt::format(
                "drone {}: its battery is at {:.2f} V, below takeoff_battery_v {:.2f} V: charge or swap it; not taking "
                "off",
                s_.uri, *t.battery_v, s_.takeoff_battery_v));
        }
        if (const double off =
                s_.initial_position ? std::hypot(t.x - s_.initial_position->x, t.y - s_.initial_position->y) : 0;
            off > s_.start_tolerance_m) {
            throw std::runtime_error(fmt::format(
                "drone {}: it estimates it is at ({:.2f}, {:.2f}), {:.2f} m from its initial_position ({:.2f}, "
                "{:.2f}); "
                "more than start_tolerance_m {} m: not taking off (is it the drone you meant, placed where the "
                "experiment says?)",
                s_.uri, t.x, t.y, off, s_.initial_position->x, s_.initial_position->y, s_.start_tolerance_m));
        }
        if (s_.arm) {
            phase_ = flight_phase::arming;
            spun_up_by_ = after(now, spin_up_timeout_s);
            out.what = pilot_order::kind::arm;
            return out;
        }
        if (become_ready()) {
            out.what = pilot_order::kind::ready;
            return out;
        }
    }
    if ((phase_ == flight_phase::arming || phase_ == flight_phase::ready) && stay_down_) {
        phase_ = flight_phase::landed;
        out.what = pilot_order::kind::landed;  // disarmed on the ground
        return out;
    }
    if (phase_ == flight_phase::arming) {
        if (t.supervisor && (*t.supervisor & supervisor_info::can_fly) == 0) {
            if (now > spun_up_by_) {
                throw std::runtime_error(fmt::format(
                    "drone {}: armed, but its supervisor did not say it can fly within {} s (supervisor.info "
                    "{:#06x}{}): check the propellers, the motors and the battery; not taking off",
                    s_.uri, spin_up_timeout_s, *t.supervisor,
                    (*t.supervisor & supervisor_info::is_armed) == 0 ? ", disarmed" : ""));
            }
            return out;
        }
        if (become_ready()) {
            out.what = pilot_order::kind::ready;
            return out;
        }
    }
    if (phase_ == flight_phase::ready) {
        return out;  // until the fleet takes off
    }
    if (phase_ == flight_phase::landed) {
        // Motors off, resent until the drone reports it is down (a lost packet must not leave it hovering at 5 cm
        // until the watchdog), for at most a second.
        if (!landed_at_) {
            landed_at_ = now;
        } else if (t.z < down_height || now - *landed_at_ >= motors_off_for) {
            out.what = pilot_order::kind::landed;
            return out;
        }
        out.what = pilot_order::kind::motors_off;
        return out;
    }
    const auto silent = now - t.last_heard;
    if (!in_gap_ && silent > gap_noted) {
        in_gap_ = true;
        gap_from_ = t.last_heard;
        out.notes.emplace_back(
            spdlog::level::warn,
            fmt::format("drone {}: no packet for {} ms (a radio dropout?); still commanding it", s_.uri, ms(silent)));
    } else if (in_gap_ && silent < period) {
        out.notes.emplace_back(spdlog::level::info, fmt::format("drone {}: packets again after {} ms of silence",
                                                                s_.uri, ms(t.last_heard - gap_from_)));
        in_gap_ = false;
    }
    if (phase_ == flight_phase::taking_off || phase_ == flight_phase::flying) {
        land_if_unsafe(t, out);
    }
    if (phase_ != flight_phase::landing && silent > link_patience) {
        out.notes.emplace_back(spdlog::level::warn, fmt::format("drone {}: no packet for {} ms: the link degraded, "
                                                                "landing",
                                                                s_.uri, link_patience.count()));
        land_by_setpoints();
    }
    if (high_level_until_ && high_level_order(now, t, out)) {
        return out;
    }
    const double dt = std::chrono::duration<double>(period).count();
    if (phase_ == flight_phase::taking_off) {
        z_target_ = std::min(s_.default_height, z_target_ + climb_rate * dt);
        if (z_target_ >= s_.default_height) {
            phase_ = flight_phase::flying;
        }
    } else if (phase_ == flight_phase::landing) {
        z_target_ = std::max(0.0, std::min(z_target_, t.z) - climb_rate * dt);
        if (z_target_ <= landed_height) {
            phase_ = flight_phase::landed;
            landed_at_ = now;
            out.what = pilot_order::kind::motors_off;
            return out;
        }
    }
    const double to_180 = std::remainder(180.0 - t.yaw_deg, 360.0);  // the reference's yaw hold
    out.yaw_rate = static_cast<float>(std::clamp(to_180, -yaw_rate_limit, yaw_rate_limit));
    if (phase_ == flight_phase::flying && s_.altitude_band) {
        // In 3D the controller's vz too, slowed near the band's edges so that the drone stops at them (and sent
        // back when outside), in a velocity-world setpoint.
        const auto [low, high] = *s_.altitude_band;
        z_target_ = t.z;  // a landing by setpoints starts where the drone is
        out.what = pilot_order::kind::velocity;
        out.vx = static_cast<float>(t.command_vx);
        out.vy = static_cast<float>(t.command_vy);
        out.vz =
            static_cast<float>(std::clamp(t.command_vz, (low - t.z) / band_approach_s, (high - t.z) / band_approach_s));
        return out;
    }
    // The controller's command is in the world frame; hover setpoints are in the body frame.
    const double yaw = t.yaw_deg * std::numbers::pi / 180;
    const double vx = phase_ == flight_phase::flying ? t.command_vx : 0;
    const double vy = phase_ == flight_phase::flying ? t.command_vy : 0;
    out.what = pilot_order::kind::hover;
    out.vx = static_cast<float>(std::cos(yaw) * vx + std::sin(yaw) * vy);
    out.vy = static_cast<float>(-std::sin(yaw) * vx + std::cos(yaw) * vy);
    out.z = static_cast<float>(z_target_);
    return out;
}

}  // namespace maf::crazyflie
