// The learning reward: each term alone, and its weights read from a config.

#include <gtest/gtest.h>

#include "swarm/reward.hpp"

namespace maf::swarm {
namespace {

const box arena{-2, 2, -2, 2, 0, 2};

/// A 2D world (heights do not count) with `points` of interest.
reward_world flat(std::vector<vec3> points = {}) {
    return {arena, std::move(points), false};
}

TEST(reward, approaching_the_nearest_point_of_interest_pays_and_leaving_it_costs) {
    reward_weights w;
    w.distance = 0;
    const std::vector<drone_step> steps{{{0, 0}, {0.1, 0}}, {{0, 1}, {0, 1.1}}};
    const auto r = reward_step(steps, flat({{1, 0}, {-1.5, 0}}), w);
    EXPECT_NEAR(r.reward[0], 10 * 0.1, 1e-12);
    EXPECT_LT(r.reward[1], 0);
    EXPECT_FALSE(r.outside[0]);
}

TEST(reward, the_distance_term_is_a_cost_per_metre) {
    reward_weights w;
    w.progress = 0;
    w.distance = 2;
    const std::vector<drone_step> steps{{{0.5, 0}, {0.5, 0}}};
    EXPECT_NEAR(reward_step(steps, flat({{0, 0}}), w).reward[0], -1.0, 1e-12);
}

TEST(reward, a_neighbour_closer_than_min_distance_costs_both) {
    reward_weights w;
    const std::vector<drone_step> close{{{0, 0}, {0, 0}}, {{0.2, 0}, {0.2, 0}}, {{1, 1}, {1, 1}}};
    const auto r = reward_step(close, flat(), w);
    EXPECT_EQ(r.reward[0], -w.crowding);
    EXPECT_EQ(r.reward[1], -w.crowding);
    EXPECT_EQ(r.reward[2], 0);
}

TEST(reward, leaving_the_arena_costs_and_is_flagged) {
    reward_weights w;
    const std::vector<drone_step> out{{{1.9, 0}, {2.1, 0}}};
    const auto r = reward_step(out, flat(), w);
    EXPECT_TRUE(r.outside[0]);
    EXPECT_EQ(r.reward[0], -w.outside);
}

TEST(reward, the_nearest_point_is_found_far_away_too) {
    reward_weights w;
    w.progress = 0;
    const std::vector<drone_step> steps{{{0, 0}, {0, 0}}};
    const reward_world far{{-1e4, 1e4, -1e4, 1e4, 0, 2}, {{500, 0}}, false};
    EXPECT_NEAR(reward_step(steps, far, w).reward[0], -500, 1e-9);
}

TEST(reward, in_a_3d_world_heights_count_for_distances_neighbours_and_the_floor_and_ceiling) {
    reward_weights w;
    w.progress = 0;
    const std::vector<vec3> poi{{0, 0, 1.5}};
    // A drone right below the point: 1 m away in space, on it in the plane.
    const std::vector<drone_step> below{{{0, 0, 0.5}, {0, 0, 0.5}}};
    EXPECT_NEAR(reward_step(below, {arena, poi, true}, w).reward[0], -1.0, 1e-12);
    EXPECT_EQ(reward_step(below, {arena, poi, false}, w).reward[0], 0);
    // Two drones stacked 1 m apart: crowded in the plane, apart in space.
    const std::vector<drone_step> stacked{{{0, 0, 0.5}, {0, 0, 0.5}}, {{0, 0, 1.5}, {0, 0, 1.5}}};
    EXPECT_EQ(reward_step(stacked, {arena, {}, true}, w).reward[0], 0);
    EXPECT_EQ(reward_step(stacked, {arena, {}, false}, w).reward[0], -w.crowding);
    // Above the ceiling is outside in 3D only.
    const std::vector<drone_step> high{{{0, 0, 1.9}, {0, 0, 2.1}}};
    EXPECT_TRUE(reward_step(high, {arena, {}, true}, w).outside[0]);
    EXPECT_FALSE(reward_step(high, {arena, {}, false}, w).outside[0]);
    const std::vector<drone_step> low{{{0, 0, 0.1}, {0, 0, -0.1}}};
    EXPECT_EQ(reward_step(low, {arena, {}, true}, w).reward[0], -w.outside);
}

TEST(reward, approaching_a_point_of_interest_along_z_pays_in_3d) {
    reward_weights w;
    w.distance = 0;
    const std::vector<drone_step> climb{{{0, 0, 0.5}, {0, 0, 0.6}}};
    EXPECT_NEAR(reward_step(climb, {arena, {{0, 0, 1.5}, {1, 1, 0}}, true}, w).reward[0], 10 * 0.1, 1e-12);
}

TEST(reward, weights_come_from_the_config_and_are_checked) {
    const json c{{"progress", 3}, {"min_distance", 0.5}};
    config_reader r(c, "reward");
    const auto w = read_reward_weights(r);
    EXPECT_EQ(w.progress, 3);
    EXPECT_EQ(w.min_distance, 0.5);
    EXPECT_EQ(w.outside, reward_weights{}.outside);
    const json bad{{"crowding", -1}};
    config_reader rb(bad, "reward");
    EXPECT_THROW(static_cast<void>(read_reward_weights(rb)), config_error);
}

}  // namespace
}  // namespace maf::swarm
