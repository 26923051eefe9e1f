// The built-in drone controllers: their decisions and their config errors.

#include "swarm/controllers.hpp"

#include "swarm/senses.hpp"

#include <gtest/gtest.h>

namespace maf::swarm {
namespace {

template <class C>
std::unique_ptr<C> make(const json& config) {
    config_reader r(config, "agents[0].params.controller.params.config");
    auto c = std::make_unique<C>(r);
    r.finish();
    return c;
}

/// The observation views `g`, a temporary that lives until the end of the full expression that calls this.
drone_observation at(double x, double y, const pooled& g = {}) {
    return {{x, y}, {}, g};
}

TEST(hill_climbing, climbs_to_the_largest_pooled_cell_and_stops_on_a_flat_field) {
    auto c = make<hill_climbing>(json::object());
    EXPECT_EQ(c->pooling(), reward::sum);
    EXPECT_EQ(c->predict(at(0, 0, {0, 0, 0, 0, 0, 0, 0, 0, 0})).in(swarm::planar_table),
              swarm::index_of(swarm::action::stop));
    EXPECT_EQ(c->predict(at(0, 0, {0, 0, 0, 0, 0, 3, 0, 0, 0})).in(swarm::planar_table),
              swarm::index_of(swarm::action::front));
    EXPECT_EQ(c->predict(at(0, 0, {5, 0, 0, 0, 0, 3, 0, 0, 0})).in(swarm::planar_table),
              swarm::index_of(swarm::action::back_right));
    EXPECT_EQ(c->predict(at(0, 0, {-1, -1, -1, -1, -1, -1, -1, -1, 2})).in(swarm::planar_table),
              swarm::index_of(swarm::action::front_left));
}

TEST(hill_climbing, reads_its_pooling_function_and_refuses_others) {
    EXPECT_EQ(make<hill_climbing>({{"pooling_function", "max"}})->pooling(), reward::max);
    EXPECT_EQ(make<hill_climbing>({{"pooling_function", "avg"}})->pooling(), reward::avg);
    try {
        static_cast<void>(make<hill_climbing>({{"pooling_function", "median"}}));
        FAIL() << "median was accepted";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[0].params.controller.params.config.pooling_function");
        EXPECT_NE(std::string(e.what()).find("\"median\""), std::string::npos) << e.what();
    }
}

TEST(go_to_point, heads_along_the_axis_of_the_larger_distance_and_stops_near_the_target) {
    auto c = make<go_to_point>({{"target_position", {{"x", 1.0}, {"y", 0.5}}}});
    EXPECT_EQ(c->predict(at(0, 0)).in(swarm::planar_table), swarm::index_of(swarm::action::front));  // dx 1 > dy 0.5
    EXPECT_EQ(c->predict(at(2, 0)).in(swarm::planar_table), swarm::index_of(swarm::action::back));   // dx -1
    EXPECT_EQ(c->predict(at(1, -1)).in(swarm::planar_table), swarm::index_of(swarm::action::left));  // dy 1.5 > dx 0
    EXPECT_EQ(c->predict(at(1, 2)).in(swarm::planar_table), swarm::index_of(swarm::action::right));  // dy -1.5
    EXPECT_EQ(c->predict(at(1.05, 0.45)).in(swarm::planar_table),
              swarm::index_of(swarm::action::stop));  // within 0.1 on both axes
    auto loose = make<go_to_point>({{"target_position", {{"x", 0.0}, {"y", 0.0}}}, {"tolerance", 0.5}});
    EXPECT_EQ(loose->predict(at(0.4, -0.4)).in(swarm::planar_table), swarm::index_of(swarm::action::stop));
}

TEST(go_to_point, needs_a_target) {
    EXPECT_THROW(static_cast<void>(make<go_to_point>(json::object())), config_error);
    EXPECT_THROW(static_cast<void>(make<go_to_point>({{"target_position", {{"x", 0}}}, {"tolerance", 0}})),
                 config_error);
}

TEST(actions, names_and_directions_follow_the_order_of_the_pooled_cells) {
    for (std::size_t k = 0; k < action_count; ++k) {
        const auto a = static_cast<action>(k);
        EXPECT_EQ(parse_action(to_string(a)), a);
        const vec2 d = direction(a);
        EXPECT_EQ(d.x, static_cast<double>(k % 3) - 1) << to_string(a);  // column j: BACK, -, FRONT
        EXPECT_EQ(d.y, static_cast<double>(k / 3) - 1) << to_string(a);  // row i: RIGHT, -, LEFT
    }
    EXPECT_FALSE(parse_action("UP").has_value());
}

TEST(go_to_point, climbs_to_a_target_with_z_and_keeps_its_height_for_one_without) {
    auto c = make<go_to_point>({{"target_position", {{"x", 1}, {"y", 0.5}, {"z", 1.5}}}});
    const std::array<double, 27> flat{};
    const auto at3 = [&](double x, double y, double z) {
        return drone_observation{{x, y, z}, {}, flat, &spatial_table};
    };
    EXPECT_EQ(spatial_table[c->predict(at3(1, 0.5, 0.5)).in(spatial_table)].name, "UP");
    EXPECT_EQ(spatial_table[c->predict(at3(1, 0.5, 2.0)).in(spatial_table)].name, "DOWN");
    EXPECT_EQ(spatial_table[c->predict(at3(0, 0.5, 1.0)).in(spatial_table)].name, "FRONT") << "dx 1 > dz 0.5";
    EXPECT_EQ(c->predict(at3(1, 0.5, 1.45)).in(spatial_table), spatial_table.stop());
    EXPECT_EQ(c->predict(at(0, 0.5)).in(planar_table), index_of(action::front)) << "a 2D drone ignores z";
    auto flat_target = make<go_to_point>({{"target_position", {{"x", 1}, {"y", 0.5}}}});
    EXPECT_EQ(flat_target->predict(at3(1, 0.5, 0.2)).in(spatial_table), spatial_table.stop()) << "no z: any height";
}

TEST(hill_climbing, climbs_the_27_pooled_values_of_a_3d_drone) {
    auto c = make<hill_climbing>(json::object());
    std::array<double, 27> g{};
    g[22] = 1;  // the centre of the upper level
    EXPECT_EQ(spatial_table[c->predict({{}, {}, g, &spatial_table}).in(spatial_table)].name, "UP");
    g.fill(0);
    EXPECT_EQ(c->predict({{}, {}, g, &spatial_table}).in(spatial_table), spatial_table.stop());
}

}  // namespace
}  // namespace maf::swarm
