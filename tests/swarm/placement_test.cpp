// Where the copies of an entry start: points, grid and uniform rules, read by the drones themselves.

#include "swarm/placement.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

namespace maf::swarm {
namespace {

position3 start_of(const json& config, std::size_t index, std::size_t count, shared_values& shared,
                   std::uint64_t run_seed = 0) {
    config_reader r(config, "agents[0].params.config");
    component_args args(r, nullptr, "", "", shared, {index, count, "agents[0]"}, run_seed);
    const position3 p = start_position(args);
    r.finish();
    return p;
}

TEST(placement, a_point_is_the_same_for_every_copy) {
    shared_values shared;
    const json config = {{"initial_position", {{"x", 1.5}, {"y", -2}, {"z", 0.3}}}};
    for (std::size_t k : {0U, 3U}) {
        const auto p = start_of(config, k, 4, shared);
        EXPECT_EQ(p.x, 1.5);
        EXPECT_EQ(p.y, -2);
        EXPECT_EQ(p.z, 0.3);
    }
    const auto origin = start_of(json::object(), 0, 1, shared);
    EXPECT_EQ(origin.x, 0);
    EXPECT_EQ(origin.z, 0);
}

TEST(placement, a_grid_spreads_the_copies_over_distinct_cells_inside_the_area) {
    shared_values shared;
    const json area = {{"x_min", 0}, {"x_max", 4}, {"y_min", 0}, {"y_max", 1}};
    const json config = {{"initial_position", {{"grid", area}, {"z", 0.5}}}};
    std::set<std::pair<double, double>> seen;
    for (std::size_t k = 0; k < 8; ++k) {
        const auto p = start_of(config, k, 8, shared);
        EXPECT_GT(p.x, 0);
        EXPECT_LT(p.x, 4);
        EXPECT_GT(p.y, 0);
        EXPECT_LT(p.y, 1);
        EXPECT_EQ(p.z, 0.5);
        seen.insert({p.x, p.y});
    }
    EXPECT_EQ(seen.size(), 8U);
    // 8 copies over 4 x 1: ceil(sqrt(32)) = 6 columns, 2 rows; the first cell's centre.
    const auto first = start_of(config, 0, 8, shared);
    EXPECT_DOUBLE_EQ(first.x, 4.0 / 12);
    EXPECT_DOUBLE_EQ(first.y, 0.25);
}

TEST(placement, uniform_copies_take_the_shared_sampler_in_order) {
    shared_values shared;
    const limits area{-1, 1, 2, 3};
    const json rule = {{"x_min", -1}, {"x_max", 1}, {"y_min", 2}, {"y_max", 3}, {"seed", 9}};
    const json config = {{"initial_position", {{"uniform", rule}}}};
    const auto expected = separated_points(area, 5, 9, 0.3);
    for (std::size_t k = 0; k < 5; ++k) {
        const auto p = start_of(config, k, 5, shared);
        EXPECT_EQ(p.x, expected[k].x) << k;
        EXPECT_EQ(p.y, expected[k].y) << k;
    }
    // Without a seed of its own, the rule takes the run's.
    json unseeded_rule = rule;
    unseeded_rule.erase("seed");
    const json unseeded = {{"initial_position", {{"uniform", unseeded_rule}}}};
    shared_values other;
    EXPECT_EQ(start_of(unseeded, 2, 5, other, 9).x, expected[2].x);
}

TEST(placement, uniform_points_stay_in_the_area_and_follow_their_seed) {
    const limits area{0, 2, -1, 0};
    const auto a = uniform_points(area, 200, 1);
    for (const auto& p : a) {
        EXPECT_GE(p.x, 0);
        EXPECT_LT(p.x, 2);
        EXPECT_GE(p.y, -1);
        EXPECT_LT(p.y, 0);
    }
    EXPECT_EQ(uniform_points(area, 200, 1)[199].x, a[199].x);
    EXPECT_NE(uniform_points(area, 200, 2)[0].x, a[0].x);
}

TEST(placement, separated_points_keep_their_distance_and_without_one_are_the_uniform_points) {
    const limits area{-2, 2, -2, 2};
    const auto apart = separated_points(area, 60, 4, 0.3);
    ASSERT_EQ(apart.size(), 60U);
    double closest = 1e9;
    for (std::size_t i = 0; i < apart.size(); ++i) {
        EXPECT_GE(apart[i].x, -2);
        EXPECT_LT(apart[i].y, 2);
        for (std::size_t j = i + 1; j < apart.size(); ++j) {
            closest = std::min(closest, std::hypot(apart[i].x - apart[j].x, apart[i].y - apart[j].y));
        }
    }
    EXPECT_GE(closest, 0.3);
    // Uniformly drawn, 60 points in 4 x 4 m come closer than 0.3 m: the separation did something.
    const auto plain = uniform_points(area, 60, 4);
    double plain_closest = 1e9;
    for (std::size_t i = 0; i < plain.size(); ++i) {
        for (std::size_t j = i + 1; j < plain.size(); ++j) {
            plain_closest = std::min(plain_closest, std::hypot(plain[i].x - plain[j].x, plain[i].y - plain[j].y));
        }
    }
    EXPECT_LT(plain_closest, 0.3);
    // The first candidate is always kept, so both start alike; 0 keeps every candidate.
    EXPECT_EQ(apart[0].x, plain[0].x);
    const auto none = separated_points(area, 60, 4, 0);
    for (std::size_t i = 0; i < plain.size(); ++i) {
        EXPECT_EQ(none[i].x, plain[i].x);
        EXPECT_EQ(none[i].y, plain[i].y);
    }
}

TEST(placement, an_impossible_separation_is_a_config_error_that_says_how_many_fit) {
    shared_values shared;
    const json unit = {{"x_min", 0}, {"x_max", 1}, {"y_min", 0}, {"y_max", 1}};
    // Disks of 0.3 m over 1.3 x 1.3 m, hexagonally packed: 0.9069 * 1.69 / (pi * 0.15^2) = 21.7.
    EXPECT_EQ(max_packed({0, 1, 0, 1}, 0.3), 21U);
    try {
        static_cast<void>(start_of({{"initial_position", {{"uniform", unit}}}}, 0, 40, shared));
        FAIL() << "40 drones 0.3 m apart fitted in 1 m^2";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("agents[0].params.config.initial_position.uniform.min_separation"),
                  std::string::npos)
            << e.what();
        EXPECT_NE(std::string(e.what()).find("at most about 21 fit"), std::string::npos) << e.what();
    }
    // Possible in principle, beyond what random placement reaches: it says how far it got.
    try {
        static_cast<void>(start_of({{"initial_position", {{"uniform", unit}}}}, 0, 17, shared));
        FAIL() << "17 drones 0.3 m apart placed at random in 1 m^2";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("random placement fitted only"), std::string::npos) << e.what();
    }
    json negative = unit;
    negative["min_separation"] = -1;
    EXPECT_THROW(static_cast<void>(start_of({{"initial_position", {{"uniform", negative}}}}, 0, 2, shared)),
                 config_error);
    json touching = unit;
    touching["min_separation"] = 0;
    EXPECT_EQ(start_of({{"initial_position", {{"uniform", touching}}}}, 39, 40, shared).x,
              uniform_points({0, 1, 0, 1}, 40, 0)[39].x);
}

TEST(placement, a_rule_with_an_empty_area_or_an_unknown_key_is_a_config_error) {
    shared_values shared;
    const json flat = {{"x_min", 1}, {"x_max", 1}, {"y_min", 0}, {"y_max", 1}};
    const json empty = {{"initial_position", {{"grid", flat}}}};
    EXPECT_THROW(static_cast<void>(start_of(empty, 0, 2, shared)), config_error);
    const json half = {{"x_min", 0}, {"x_max", 1}};
    const json missing = {{"initial_position", {{"uniform", half}}}};
    EXPECT_THROW(static_cast<void>(start_of(missing, 0, 2, shared)), config_error);
    const json unit = {{"x_min", 0}, {"x_max", 1}, {"y_min", 0}, {"y_max", 1}};
    const json unknown = {{"initial_position", {{"grid", unit}, {"x", 3}}}};
    EXPECT_THROW(static_cast<void>(start_of(unknown, 0, 2, shared)), config_error);
}

}  // namespace
}  // namespace maf::swarm
