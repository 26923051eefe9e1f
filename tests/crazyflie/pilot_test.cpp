// CFDrone2D's pilot as a state machine: the flight it commands from what the drone reports, tick by tick,
// without threads, sockets or a drone.

#include "crazyflie/pilot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace maf::crazyflie {
namespace {

using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;
using kind = pilot_order::kind;

/// A pilot and a drone that reports what it is told, one tick after another.
struct flight {
    explicit flight(pilot_settings s = {"udp://drone", 0.5, 0, 10, std::nullopt, 0.5}, bool variances = true)
        : pilot(std::move(s)) {
        pilot.start(now, variances);
        drone.last_heard = now;
    }
    /// One tick, the drone heard from just before unless `silent`.
    pilot_order tick(bool silent = false) {
        now += pilot_machine::period;
        if (!silent) {
            drone.last_heard = now - 1ms;
        }
        auto order = pilot.tick(now, drone);
        if (order.what == kind::hover) {
            drone.z = order.z;  // it holds the height it is told
        }
        return order;
    }
    /// The next tick refuses to fly: it throws, saying `why`.
    void expect_refusal(const std::string& why) {
        try {
            static_cast<void>(tick());
            ADD_FAILURE() << "flew on: expected \"" << why << "\"";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
        }
    }
    /// Ticks until the order is not `what` (at most `limit` ticks); how many there were.
    int ticks_while(kind what, int limit = 1000) {
        for (int n = 0; n < limit; ++n) {
            if (tick().what != what) {
                return n;
            }
        }
        return limit;
    }
    clock_type::time_point now = clock_type::now();
    pilot_machine pilot;
    telemetry drone;
};

TEST(pilot_machine, waits_for_a_settled_estimate_climbs_at_20_cm_per_s_and_flies_the_command_in_the_body_frame) {
    flight f;
    f.drone.estimate_problem = "kalman.varPX moved";
    for (int i = 0; i < 20; ++i) {
        EXPECT_EQ(f.tick().what, kind::nothing) << "on the ground while the estimate moves";
    }
    f.drone.estimate_problem.clear();
    auto order = f.tick();
    ASSERT_EQ(order.what, kind::hover);
    EXPECT_FLOAT_EQ(order.z, 0.01F) << "0.2 m/s for 50 ms";
    EXPECT_EQ(f.pilot.phase(), flight_phase::taking_off);
    f.drone.command_vx = 0.3;  // ignored while it climbs
    EXPECT_FLOAT_EQ(f.tick().vx, 0);
    const int climbing = f.ticks_while(kind::hover, 200);
    EXPECT_EQ(climbing, 200) << "it keeps hovering";
    EXPECT_EQ(f.pilot.phase(), flight_phase::flying);
    EXPECT_NEAR(f.drone.z, 0.5, 1e-6);
    f.drone.yaw_deg = 90;  // facing +y: the world's +x is the body's -y
    order = f.tick();
    EXPECT_NEAR(order.vx, 0, 1e-6);
    EXPECT_NEAR(order.vy, -0.3, 1e-6);
    EXPECT_FLOAT_EQ(order.yaw_rate, 5) << "turned toward 180 degrees at the reference's 5 deg/s";
}

TEST(pilot_machine, without_variances_waits_two_seconds_and_never_past_the_settle_time) {
    flight f({"udp://drone", 0.5, 0, 10, std::nullopt, 0.5}, false);
    f.drone.estimate_problem = "not judged without variances";
    EXPECT_EQ(f.ticks_while(kind::nothing), 39) << "2 s of 50 ms ticks";
    flight g({"udp://drone", 0.5, 3, 10, std::nullopt, 0.5});
    EXPECT_EQ(g.ticks_while(kind::nothing), 59) << "kalman_settle_s 3";
}

TEST(pilot_machine, refuses_to_take_off_on_an_estimate_that_never_settles_or_far_from_its_start) {
    flight f({"udp://drone-7", 0.5, 0, 1, std::nullopt, 0.5});
    f.drone.estimate_problem = "kalman.varPX is 100, the filter's ceiling";
    EXPECT_EQ(f.ticks_while(kind::nothing, 20), 20);
    f.expect_refusal(
        "udp://drone-7: the position estimate did not settle within 1 s "
        "(kalman.varPX is 100, the filter's ceiling)");
    flight far({"udp://drone-8", 0.5, 0, 10, swarm::vec2{1, 1}, 0.5});
    far.drone.x = 1.4;
    far.drone.y = 1.4;
    far.expect_refusal("0.57 m from its initial_position");
    far.drone.x = 1.3;  // 0.42 m
    EXPECT_EQ(far.tick().what, kind::hover);
}

TEST(pilot_machine, arms_only_once_the_estimate_has_settled_and_climbs_once_the_supervisor_says_it_can_fly) {
    // Armed on connecting, a Bolt waited out the estimate (and a fleet's connects) armed: the firmware disarms
    // one that has not flown 30 s after arming.
    flight f;
    f.pilot.arm_before_take_off(true);
    f.drone.estimate_problem = "3 of 10 variance samples so far";
    f.drone.supervisor = supervisor_info::can_arm;
    EXPECT_EQ(f.ticks_while(kind::nothing, 40), 40) << "not armed while the estimate settles";
    f.drone.estimate_problem.clear();
    EXPECT_EQ(f.tick().what, kind::arm);
    EXPECT_EQ(f.pilot.phase(), flight_phase::arming);
    f.drone.supervisor = supervisor_info::is_armed;  // spinning up
    EXPECT_EQ(f.ticks_while(kind::nothing, 10), 10) << "no setpoint before it can fly";
    f.drone.supervisor = supervisor_info::is_armed | supervisor_info::can_fly;
    EXPECT_EQ(f.tick().what, kind::hover);
    EXPECT_EQ(f.pilot.phase(), flight_phase::taking_off);

    flight stuck;
    stuck.pilot.arm_before_take_off(true);
    stuck.drone.supervisor = supervisor_info::can_arm;
    EXPECT_EQ(stuck.tick().what, kind::arm);
    EXPECT_EQ(stuck.ticks_while(kind::nothing, 60), 60) << "3 s for the spin-up";
    stuck.expect_refusal(
        "udp://drone: armed, but its supervisor did not say it can fly within 3 s "
        "(supervisor.info 0x0001, disarmed)");

    flight told_to_land;
    told_to_land.pilot.arm_before_take_off(true);
    told_to_land.drone.supervisor = supervisor_info::is_armed;
    EXPECT_EQ(told_to_land.tick().what, kind::arm);
    EXPECT_FALSE(told_to_land.pilot.land());
    EXPECT_EQ(told_to_land.tick().what, kind::landed) << "disarmed on the ground";
}

TEST(pilot_machine, refuses_to_take_off_on_a_flat_battery_and_lands_on_a_low_one_or_outside_the_geofence) {
    flight flat;
    flat.drone.battery_v = 3.52;
    flat.expect_refusal("udp://drone: its battery is at 3.52 V, below takeoff_battery_v 3.70 V");

    flight low;
    low.drone.battery_v = 4.0;
    EXPECT_EQ(low.ticks_while(kind::hover, 100), 100);
    ASSERT_EQ(low.pilot.phase(), flight_phase::flying);
    low.drone.battery_v = 3.1;
    low.drone.power_state = power_low;
    const auto order = low.tick();
    ASSERT_EQ(order.safety.size(), 1U);
    EXPECT_EQ(order.safety[0], "drone udp://drone: battery low (pm.state 3, 3.10 V): landing");
    EXPECT_EQ(low.pilot.phase(), flight_phase::landing);
    EXPECT_TRUE(low.tick().safety.empty()) << "said once";

    flight fenced;
    fenced.pilot.settings().geofence = swarm::limits{-1, 1, -1, 1};
    EXPECT_EQ(fenced.ticks_while(kind::hover, 100), 100);
    fenced.drone.x = 1.25;  // within the 0.3 m margin
    EXPECT_TRUE(fenced.tick().safety.empty());
    fenced.drone.x = 1.35;
    const auto out = fenced.tick();
    ASSERT_EQ(out.safety.size(), 1U);
    EXPECT_EQ(out.safety[0],
              "drone udp://drone: its estimate (1.35, 0.00) left the arena (x -1 to 1, y -1 to 1) by "
              "more than geofence_margin_m 0.3 m: landing");
    EXPECT_EQ(fenced.pilot.phase(), flight_phase::landing);
}

/// `n` samples of the variances `v` (all three axes) and the Lighthouse status.
void feed(estimate_watch& w, std::size_t n, double v, std::uint8_t status = lighthouse_to_estimator) {
    for (std::size_t i = 0; i < n; ++i) {
        w.add({v, v, v}, status);
    }
}

TEST(estimate_watch, wants_ten_samples_of_still_small_variances_as_cflib_and_refuses_the_flat_ceiling) {
    estimate_watch w(0.001, false);
    feed(w, 9, 1e-5);
    EXPECT_EQ(w.problem(), "9 of 10 variance samples so far");
    feed(w, 1, 1e-5);
    EXPECT_EQ(w.problem(), "");
    EXPECT_EQ(variance_period_ms * variance_samples, 5000) << "cflib's reset_estimator: 10 samples at 500 ms";

    estimate_watch blind(0.001, false);
    feed(blind, 10, kalman_variance_ceiling);  // no measurement: flat, so the spread alone says settled
    EXPECT_EQ(blind.problem(),
              "kalman.varPX is 100, the filter's ceiling: no position measurement reaches the estimator");

    estimate_watch loose(0.001, false);
    feed(loose, 10, 0.004);
    EXPECT_EQ(loose.problem(), "kalman.varPX is 0.004, above max_position_variance 0.001 m^2");
    estimate_watch uwb(0.01, false);
    feed(uwb, 10, 0.004);
    EXPECT_EQ(uwb.problem(), "") << "a larger max_position_variance accepts it";

    estimate_watch moving(0.01, false);
    feed(moving, 9, 0.004);
    moving.add({0.004, 0.0052, 0.004});
    EXPECT_EQ(moving.problem(), "kalman.varPY moved by 0.0012 over the last 10 samples (settled: less than 0.001)");
    feed(moving, 9, 0.004);
    EXPECT_EQ(moving.problem(), "kalman.varPY moved by 0.0012 over the last 10 samples (settled: less than 0.001)")
        << "still in the window";
    feed(moving, 1, 0.004);
    EXPECT_EQ(moving.problem(), "");

    estimate_watch nan(0.001, false);
    feed(nan, 10, std::nan(""));
    EXPECT_NE(nan.problem(), "") << "a NaN variance is no fix";
}

TEST(estimate_watch, with_a_lighthouse_deck_wants_its_sweeps_sent_to_the_estimator) {
    estimate_watch w(0.001, true);
    feed(w, 10, 1e-5, 0);
    EXPECT_EQ(w.problem(), "lighthouse.status is 0 (no base station received, not 2: sweeps sent to the estimator)");
    feed(w, 1, 1e-5, 1);
    EXPECT_EQ(w.problem(),
              "lighthouse.status is 1 (base stations received, their geometry or calibration missing, "
              "not 2: sweeps sent to the estimator)");
    feed(w, 1, 1e-5, 2);
    EXPECT_EQ(w.problem(), "");
    estimate_watch without_deck(0.001, false);
    feed(without_deck, 10, 1e-5, 0);
    EXPECT_EQ(without_deck.problem(), "") << "the status is not judged without the deck (a motion-capture fix)";
}

TEST(pilot_machine, lands_cuts_the_motors_until_the_drone_is_down_and_never_flies_if_told_first) {
    flight grounded;
    EXPECT_FALSE(grounded.pilot.land());
    EXPECT_EQ(grounded.tick().what, kind::never_flew);

    flight f;
    f.ticks_while(kind::hover, 100);
    EXPECT_TRUE(f.pilot.land());
    EXPECT_FALSE(f.pilot.land()) << "once";
    const int descending = f.ticks_while(kind::hover);
    EXPECT_EQ(descending, 44) << "from 0.5 m to 0.05 m at 1 cm a tick";
    EXPECT_EQ(f.pilot.phase(), flight_phase::landed);
    f.drone.z = 0.04;
    EXPECT_EQ(f.tick().what, kind::motors_off) << "resent while the drone is not down";
    f.drone.z = 0.01;
    EXPECT_EQ(f.tick().what, kind::landed);

    flight stuck;
    stuck.ticks_while(kind::hover, 100);
    static_cast<void>(stuck.pilot.land());
    static_cast<void>(stuck.ticks_while(kind::hover));
    stuck.drone.z = 0.04;  // never reports it is down
    EXPECT_EQ(stuck.ticks_while(kind::motors_off), 19) << "for a second at most";
}

/// A flight whose pilot waits for the fleet's take-off.
flight together() {
    pilot_settings s{"udp://drone", 0.5, 0, 10, std::nullopt, 0.5};
    s.take_off_together = true;
    return flight(s);
}

/// together(), taken off with the fleet by the high-level commander, and now flown by setpoints at 0.5 m.
flight flown_up_together() {
    flight f = together();
    static_cast<void>(f.tick());
    EXPECT_TRUE(f.pilot.take_off(f.now));
    EXPECT_EQ(f.tick().what, kind::take_off);
    f.drone.z = 0.5;
    static_cast<void>(f.ticks_while(kind::nothing));
    EXPECT_EQ(f.pilot.phase(), flight_phase::flying);
    return f;
}

TEST(pilot_machine, takes_off_and_lands_with_the_fleet_by_the_high_level_commander_sending_no_setpoint_meanwhile) {
    flight f = together();
    EXPECT_EQ(f.tick().what, kind::ready) << "once";
    EXPECT_EQ(f.pilot.phase(), flight_phase::ready);
    EXPECT_EQ(f.ticks_while(kind::nothing, 100), 100) << "waits for the others";
    EXPECT_TRUE(f.pilot.take_off(f.now));
    EXPECT_FALSE(f.pilot.take_off(f.now)) << "once";
    EXPECT_EQ(f.tick().what, kind::take_off);
    EXPECT_DOUBLE_EQ(high_level_duration_s(pilot_settings{"", 0.5, 0, 10, std::nullopt, 0.5}), 1) << "at least 1 s";
    EXPECT_DOUBLE_EQ(high_level_duration_s(pilot_settings{"", 1.5, 0, 10, std::nullopt, 0.5}), 3) << "1.5 m at 0.5 m/s";
    // 1 s of 50 ms ticks, the first spent on the command: no setpoint, which would outrank the commander.
    f.drone.z = 0.5;
    EXPECT_EQ(f.ticks_while(kind::nothing), 18);
    EXPECT_EQ(f.pilot.phase(), flight_phase::flying);

    EXPECT_TRUE(f.pilot.land(f.now));
    EXPECT_EQ(f.tick().what, kind::land);
    EXPECT_EQ(f.ticks_while(kind::hand_over), 18) << "the priority handed over each tick while it descends";
    EXPECT_EQ(f.pilot.phase(), flight_phase::landing) << "still at 0.5 m: not landed";
    f.drone.z = 0.04;
    EXPECT_EQ(f.ticks_while(kind::hover), 0);
}

TEST(pilot_machine, flies_a_3d_drone_by_velocity_world_setpoints_kept_in_its_altitude_band) {
    pilot_settings s{"udp://drone", 0.5, 0, 10, std::nullopt, 0.5};
    s.take_off_together = true;
    s.altitude_band = std::pair(0.2, 1.0);
    flight f(s);
    static_cast<void>(f.tick());
    EXPECT_TRUE(f.pilot.take_off(f.now));
    EXPECT_EQ(f.tick().what, kind::take_off);
    f.drone.z = 0.5;
    static_cast<void>(f.ticks_while(kind::nothing));
    ASSERT_EQ(f.pilot.phase(), flight_phase::flying);
    f.drone.yaw_deg = 90;
    f.drone.command_vx = 0.3;
    f.drone.command_vz = 0.35;
    auto order = f.tick();
    ASSERT_EQ(order.what, kind::velocity);
    EXPECT_FLOAT_EQ(order.vx, 0.3F) << "world frame: no turn by the yaw";
    EXPECT_FLOAT_EQ(order.vz, 0.35F) << "0.5 m below the band's top: the command as it is";
    f.drone.z = 0.9;
    EXPECT_FLOAT_EQ(f.tick().vz, 0.2F) << "0.1 m below the top: slowed to reach it in 0.5 s";
    f.drone.z = 1.05;
    EXPECT_LT(f.tick().vz, 0.0F) << "above the band: sent back";
    f.drone.z = 0.25;
    f.drone.command_vz = -0.35;
    EXPECT_FLOAT_EQ(f.tick().vz, -0.1F) << "near the bottom, going down: slowed";
    f.drone.z = 1.4;  // past the top by more than the margin (0.3 m)
    order = f.tick();
    EXPECT_EQ(f.pilot.phase(), flight_phase::landing);
    ASSERT_EQ(order.safety.size(), 1U);
    EXPECT_NE(order.safety[0].find("above its altitude band"), std::string::npos) << order.safety[0];
    EXPECT_EQ(order.what, kind::hover) << "it lands by setpoints, from where it is";
    EXPECT_LE(order.z, 1.4F);
}

TEST(pilot_machine, goes_on_by_setpoints_from_where_the_drone_is_when_the_high_level_commander_does_not_take) {
    flight climb = together();
    static_cast<void>(climb.tick());
    ASSERT_TRUE(climb.pilot.take_off(climb.now));
    climb.drone.z = 0.12;
    EXPECT_EQ(climb.tick().what, kind::take_off);
    climb.pilot.high_level_refused();  // it answered EBUSY, or never
    const auto order = climb.tick();
    ASSERT_EQ(order.what, kind::hover);
    EXPECT_FLOAT_EQ(order.z, 0.13F) << "climbing from its height, not from the ground";

    flight unmoved = together();
    static_cast<void>(unmoved.tick());
    ASSERT_TRUE(unmoved.pilot.take_off(unmoved.now));
    EXPECT_EQ(unmoved.tick().what, kind::take_off);
    EXPECT_EQ(unmoved.ticks_while(kind::nothing), 18);  // 1 s, and still on the ground
    EXPECT_EQ(unmoved.pilot.phase(), flight_phase::taking_off) << "on by setpoints";

    flight stays = flown_up_together();
    ASSERT_TRUE(stays.pilot.land(stays.now));
    EXPECT_EQ(stays.tick().what, kind::land);
    stays.pilot.high_level_refused();
    const auto down = stays.tick();
    ASSERT_EQ(down.what, kind::hover);
    EXPECT_FLOAT_EQ(down.z, 0.49F) << "descending from its height";

    flight low = flown_up_together();
    low.drone.power_state = power_low;
    const auto landing = low.tick();
    EXPECT_EQ(landing.what, kind::hover) << "a landing of its own: by setpoints";
    EXPECT_EQ(landing.safety.size(), 1U);

    flight told = together();
    static_cast<void>(told.tick());
    EXPECT_FALSE(told.pilot.land());
    EXPECT_EQ(told.tick().what, kind::landed) << "never took off: disarmed on the ground";
}

TEST(pilot_machine, notes_radio_gaps_and_lands_when_the_link_is_silent_for_a_second) {
    flight f;
    f.ticks_while(kind::hover, 100);
    pilot_order order;
    for (int i = 0; i < 11 && order.notes.empty(); ++i) {
        order = f.tick(true);
    }
    ASSERT_EQ(order.notes.size(), 1U);
    EXPECT_EQ(order.notes[0].first, spdlog::level::warn);
    EXPECT_NE(order.notes[0].second.find("no packet for 5"), std::string::npos) << order.notes[0].second;
    EXPECT_EQ(f.pilot.phase(), flight_phase::flying) << "still commanded through a short gap";
    order = f.tick();
    ASSERT_EQ(order.notes.size(), 1U);
    EXPECT_NE(order.notes[0].second.find("packets again after"), std::string::npos) << order.notes[0].second;
    for (int i = 0; i < 21 && f.pilot.phase() != flight_phase::landing; ++i) {
        order = f.tick(true);
    }
    EXPECT_EQ(f.pilot.phase(), flight_phase::landing);
    EXPECT_NE(order.notes.back().second.find("the link degraded, landing"), std::string::npos);
}

}  // namespace
}  // namespace maf::crazyflie
