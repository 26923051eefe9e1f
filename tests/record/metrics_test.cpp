// `maf metrics` figures on a hand-made run whose answers are known.

#include "record/metrics.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <fstream>
#include <random>
#include <vector>

#include "run_files.hpp"

namespace maf::record {
namespace {

TEST(metrics, of_a_small_run_are_the_hand_computed_ones) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    const auto m = run_metrics(dir.path(), 0.6);
    EXPECT_EQ(m["agents"], 2);
    EXPECT_EQ(m["steps"], 3);
    EXPECT_DOUBLE_EQ(m["duration_s"].get<double>(), 0.2);
    // Distances A-B: 0.5, hypot(0.2, 0.4) = 0.447, hypot(1.7, 0.4) = 1.746.
    EXPECT_NEAR(m["min_pairwise_distance"]["distance_m"].get<double>(), std::hypot(0.2, 0.4), 1e-12);
    EXPECT_DOUBLE_EQ(m["min_pairwise_distance"]["time_s"].get<double>(), 0.1);
    EXPECT_EQ(m["close_encounters"]["count"], 2);  // below 0.6 m at t = 0 and 0.1
    EXPECT_EQ(m["steps_outside_limits"], 1);
    const auto& a = m["per_agent"]["A"];
    const auto& b = m["per_agent"]["B"];
    EXPECT_NEAR(a["path_length_m"].get<double>(), 0.5, 1e-12);
    EXPECT_NEAR(b["path_length_m"].get<double>(), 1.5, 1e-12);
    EXPECT_EQ(b["steps_outside_limits"], 1);
    // A: 1, hypot(0.7, 0.4), hypot(0.7, 0.4) from the point (1, 0).
    EXPECT_NEAR(a["mean_distance_to_nearest_poi_m"].get<double>(), (1 + 2 * std::hypot(0.7, 0.4)) / 3, 1e-12);
    EXPECT_NEAR(b["mean_distance_to_nearest_poi_m"].get<double>(), (0.5 + 0.5 + 1.0) / 3, 1e-12);
}

TEST(metrics, in_a_3d_world_distances_are_in_space_and_the_ceiling_is_a_limit) {
    const test::temp_dir dir;
    const auto& d = dir.path();
    std::ofstream(d / "config.json") << R"({"run": {"name": "small_3d"}, "environments": [{"class_name":
        "FieldModulationEnvironment", "params": {"config": {"space_limit": {"x_min": -2.5, "x_max": 1.5,
        "y_min": -1.0, "y_max": 2.0, "z_min": 0, "z_max": 2}}}}]})";
    // A sits 1 m below B, which then climbs through the ceiling.
    std::ofstream(d / "positions.csv") << "time_s,agent_id,x,y,z,action\n"
                                          "0.000,A,0,0,0.5,STOP\n"
                                          "0.000,B,0,0,1.5,STOP\n"
                                          "0.100,A,0,0,0.5,STOP\n"
                                          "0.100,B,0,0,2.5,UP\n";
    std::ofstream(d / "points_of_interest.csv") << "time_s,index,x,y,z\n"
                                                   "0.000,0,0,0,1.0\n"
                                                   "0.000,1,3,0,0.5\n";
    const auto m = run_metrics(d, 0.6);
    EXPECT_NEAR(m["min_pairwise_distance"]["distance_m"].get<double>(), 1.0, 1e-12) << "stacked drones are apart";
    EXPECT_EQ(m["close_encounters"]["count"], 0);
    EXPECT_EQ(m["steps_outside_limits"], 1) << "above z_max";
    EXPECT_NEAR(m["per_agent"]["B"]["path_length_m"].get<double>(), 1.0, 1e-12) << "a climb is a path";
    EXPECT_NEAR(m["per_agent"]["A"]["mean_distance_to_nearest_poi_m"].get<double>(), 0.5, 1e-12);
    EXPECT_NEAR(m["per_agent"]["B"]["mean_distance_to_nearest_poi_m"].get<double>(), (0.5 + 1.5) / 2, 1e-12);
    // The same records in a 2D world: heights do not count.
    std::ofstream(d / "config.json") << R"({"run": {"name": "small_2d"}})";
    const auto flat = run_metrics(d, 0.6);
    EXPECT_EQ(flat["min_pairwise_distance"]["distance_m"].get<double>(), 0);
    EXPECT_EQ(flat["per_agent"]["B"]["path_length_m"].get<double>(), 0);
}

TEST(metrics, speeds_their_spread_and_the_largest_acceleration_come_from_the_positions) {
    const test::temp_dir dir;
    const auto& d = dir.path();
    std::ofstream(d / "config.json") << R"({"run": {"name": "speeds"}})";
    // A: 0.1 m then 0.3 m along x, then 0.3 m along y in 0.1 s steps (1, 3 and 3 m/s); B stands still.
    std::ofstream(d / "positions.csv") << "time_s,agent_id,x,y,z,action\n"
                                          "0.000,A,0,0,0,STOP\n0.000,B,5,5,0,STOP\n"
                                          "0.100,A,0.1,0,0,FRONT\n0.100,B,5,5,0,STOP\n"
                                          "0.200,A,0.4,0,0,FRONT\n0.200,B,5,5,0,STOP\n"
                                          "0.300,A,0.4,0.3,0,LEFT\n0.300,B,5,5,0,STOP\n";
    const auto m = run_metrics(d, 0.6);
    const auto& a = m["per_agent"]["A"];
    EXPECT_NEAR(a["mean_speed_mps"].get<double>(), 7.0 / 3, 1e-9);
    const double mean = 7.0 / 3;
    EXPECT_NEAR(a["speed_spread_mps"].get<double>(),
                std::sqrt(((1 - mean) * (1 - mean) + 2 * (3 - mean) * (3 - mean)) / 3), 1e-9);
    // From (1, 0) to (3, 0) m/s is 20 m/s^2; from (3, 0) to (0, 3), hypot(3, 3) / 0.1.
    EXPECT_NEAR(a["max_acceleration_mps2"].get<double>(), std::hypot(3.0, 3.0) / 0.1, 1e-9);
    EXPECT_EQ(m["per_agent"]["B"]["mean_speed_mps"].get<double>(), 0);
    EXPECT_EQ(m["per_agent"]["B"]["max_acceleration_mps2"].get<double>(), 0);
}

TEST(metrics, without_walls_report_no_limit_figure) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    std::filesystem::remove(dir.path() / "config.json");
    EXPECT_TRUE(run_metrics(dir.path())["steps_outside_limits"].is_null());
}

}  // namespace
}  // namespace maf::record

namespace maf::test {
namespace {

TEST(metrics, the_grid_gives_the_exhaustive_pairs_and_encounters) {
    std::mt19937_64 rng(7);
    for (const std::size_t n : {0U, 1U, 2U, 3U, 17U, 200U, 1500U}) {
        for (const double spread : {0.5, 5.0, 60.0}) {  // crowded to sparse (most nearest neighbours far)
            std::uniform_real_distribution<double> u(-spread, spread);
            std::vector<swarm::vec2> p(n);
            for (auto& q : p) {
                q = {u(rng), u(rng)};
            }
            if (n > 3) {
                p[n - 1] = p[1];  // a tie at distance 0
            }
            // In the plane, and in space with heights that spread as much (a 3D world's).
            std::vector<double> z(n);
            for (auto& h : z) {
                h = u(rng);
            }
            if (n > 3) {
                z[n - 1] = z[1];
            }
            for (const auto heights : {std::span<const double>(), std::span<const double>(z)}) {
                const auto fast = record::pair_figures_of(p, 0.3, heights);
                const auto slow = record::pair_figures_exhaustive(p, 0.3, heights);
                const auto where = fmt::format("{} agents, spread {}, {}", n, spread, heights.empty() ? "2D" : "3D");
                EXPECT_EQ(fast.encounters, slow.encounters) << where;
                EXPECT_EQ(fast.min_distance, slow.min_distance) << where;
                EXPECT_EQ(fast.first, slow.first) << where;
                EXPECT_EQ(fast.second, slow.second) << where;
            }
        }
    }
}

}  // namespace
}  // namespace maf::test
