// The learning reward: each term alone, and its weights read from a config.

#include <gtest/gtest.h>

#include "swarm/reward.hpp"

namespace maf::swarm {
namespace {

const limits arena{-2, 2, -2, 2};

TEST(reward, approaching_the_nearest_point_of_interest_pays_and_leaving_it_costs) {
    reward_weights w;
    w.distance = 0;
    const std::vector<vec2> poi{{1, 0}, {-1.5, 0}};
    const std::vector<drone_step> steps{{{0, 0}, {0.1, 0}}, {{0, 1}, {0, 1.1}}};
    const auto r = reward_step(steps, poi, arena, w);
    EXPECT_NEAR(r.reward[0], 10 * 0.1, 1e-12);
    EXPECT_LT(r.reward[1], 0);
    EXPECT_FALSE(r.outside[0]);
}

TEST(reward, the_distance_term_is_a_cost_per_metre) {
    reward_weights w;
    w.progress = 0;
    w.distance = 2;
    const std::vector<vec2> poi{{0, 0}};
    const std::vector<drone_step> steps{{{0.5, 0}, {0.5, 0}}};
    EXPECT_NEAR(reward_step(steps, poi, arena, w).reward[0], -1.0, 1e-12);
}

TEST(reward, a_neighbour_closer_than_min_distance_costs_both) {
    reward_weights w;
    const std::vector<drone_step> close{{{0, 0}, {0, 0}}, {{0.2, 0}, {0.2, 0}}, {{1, 1}, {1, 1}}};
    const auto r = reward_step(close, {}, arena, w);
    EXPECT_EQ(r.reward[0], -w.crowding);
    EXPECT_EQ(r.reward[1], -w.crowding);
    EXPECT_EQ(r.reward[2], 0);
}

TEST(reward, leaving_the_arena_costs_and_is_flagged) {
    reward_weights w;
    const std::vector<drone_step> out{{{1.9, 0}, {2.1, 0}}};
    const auto r = reward_step(out, {}, arena, w);
    EXPECT_TRUE(r.outside[0]);
    EXPECT_EQ(r.reward[0], -w.outside);
}

TEST(reward, the_nearest_point_is_found_far_away_too) {
    reward_weights w;
    w.progress = 0;
    const std::vector<vec2> poi{{500, 0}};
    const std::vector<drone_step> steps{{{0, 0}, {0, 0}}};
    EXPECT_NEAR(reward_step(steps, poi, {-1e4, 1e4, -1e4, 1e4}, w).reward[0], -500, 1e-9);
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
