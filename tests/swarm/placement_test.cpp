// Where the copies of an entry start: points, grid and uniform rules, read by the drones themselves.

#include "swarm/placement.hpp"

#include <gtest/gtest.h>

#include <set>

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
    const auto expected = uniform_points(area, 5, 9);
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
