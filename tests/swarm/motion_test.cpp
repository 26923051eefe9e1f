// A drone's motion (swarm/motion.hpp): table actions at max_vel, continuous actions within it, max_accel's limit
// on every kind, over random action sequences in 2D and 3D.

#include "swarm/motion.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace maf::swarm {
namespace {

double norm(vec3 v) {
    return std::sqrt(v.x * v.x + v.y * v.y + v.z * v.z);
}

TEST(motion, an_action_beyond_the_drones_table_is_an_error_naming_both) {
    drone_motion planar(planar_table, {});
    drone_motion spatial(spatial_table, {});
    EXPECT_EQ(spatial.next(action_id::at(20), 0.1).action, spatial_table[20].name);
    try {
        static_cast<void>(planar.next(action_id::at(20), 0.1));
        FAIL() << "a 2D drone took action 20";
    } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "the controller chose action 20, but this drone has 9 actions (0 to 8)");
    }
    EXPECT_THROW(static_cast<void>(planar.next(action_id::velocity({NAN, 0, 0}), 0.1)), std::runtime_error);
}

TEST(motion, table_actions_fly_as_before_and_velocities_are_named_by_their_nearest_direction) {
    drone_motion m(planar_table, {0.35, 0, false});
    const auto front_left = m.next(action::front_left, 0.1);
    EXPECT_EQ(front_left.velocity.x, 0.35);
    EXPECT_EQ(front_left.velocity.y, 0.35) << "the paper's diagonals are sqrt(2) faster";
    EXPECT_FALSE(front_left.off_table);
    const auto steer = m.next(action_id::polar(0.2, 3.0), 0.1);
    EXPECT_TRUE(steer.off_table);
    EXPECT_EQ(steer.action, "BACK");
    EXPECT_NEAR(norm(steer.velocity), 0.2, 1e-12);
    EXPECT_EQ(m.next(action_id::velocity({0.0005, 0, 0}), 0.1).action, "STOP");
    drone_motion up(spatial_table, {0.5, 0, true});
    const auto climb = up.next(action_id::polar(1.0, 0.0, 1.2), 0.1);
    EXPECT_NEAR(norm(climb.velocity), 0.5, 1e-12) << "clamped to max_vel";
    EXPECT_EQ(climb.action, "UP");
    EXPECT_EQ(up.next(action_id::at(26), 0.1).velocity.z, 0.5 / std::sqrt(3.0)) << "normalised diagonals";
}

/// Random sequences of every kind of action: table ones (a 2D `action`, an index), velocities of any size and
/// polar ones; the speed never passes max_vel (the table's diagonals aside, as the paper flies them, and under
/// max_accel on the way down from one), a 2D drone never climbs, and with max_accel no step changes the velocity
/// by more than max_accel * dt.
TEST(motion, the_speed_and_acceleration_limits_hold_over_random_action_sequences) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-2, 2);
    for (const auto* table : {&planar_table, &spatial_table}) {
        for (const double accel : {0.0, 0.5, 3.0}) {
            for (const bool normalise : {false, true}) {
                const motion_limits limits{0.35, accel, normalise};
                drone_motion m(*table, limits);
                vec3 last{};
                for (int step = 0; step < 5000; ++step) {
                    const double dt = std::uniform_real_distribution<double>(0.01, 0.2)(rng);
                    const int kind = static_cast<int>(rng() % 4);
                    const action_id a = kind == 0   ? action_id(static_cast<action>(rng() % 9))
                                        : kind == 1 ? action_id::at(rng() % table->size())
                                        : kind == 2 ? action_id::velocity({u(rng), u(rng), u(rng)})
                                                    : action_id::polar(u(rng), u(rng) * 2, u(rng));
                    const auto s = m.next(a, dt);
                    const double speed = norm(s.velocity);
                    const double allowed = normalise || a.continuous() ? 0.35 : 0.35 * std::sqrt(table->dimensions());
                    // Under max_accel a step is on its way from the last velocity to the one allowed.
                    const double most = accel > 0 ? std::max(allowed, norm(last)) : allowed;
                    ASSERT_LE(speed, most + 1e-12) << "step " << step;
                    if (table->dimensions() == 2) {
                        ASSERT_EQ(s.velocity.z, 0) << "a 2D drone flies level";
                    }
                    if (accel > 0) {
                        const vec3 change{s.velocity.x - last.x, s.velocity.y - last.y, s.velocity.z - last.z};
                        ASSERT_LE(norm(change), accel * dt + 1e-12) << "step " << step;
                    }
                    ASSERT_TRUE(table->find(s.action).has_value());
                    last = s.velocity;
                }
            }
        }
    }
}

TEST(motion, max_accel_is_read_and_checked) {
    const json c{{"max_accel", 1.5}};
    config_reader r(c, "agents[0].params.config");
    EXPECT_EQ(read_motion_limits(r, 0.3).max_accel, 1.5);
    const json bad{{"max_accel", -1}};
    config_reader rb(bad, "agents[0].params.config");
    EXPECT_THROW(static_cast<void>(read_motion_limits(rb, 0.3)), config_error);
}

}  // namespace
}  // namespace maf::swarm
