// `maf metrics` figures on a hand-made run whose answers are known.

#include "record/metrics.hpp"

#include <gtest/gtest.h>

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
            const auto fast = record::pair_figures_of(p, 0.3);
            const auto slow = record::pair_figures_exhaustive(p, 0.3);
            EXPECT_EQ(fast.encounters, slow.encounters) << n << " " << spread;
            EXPECT_EQ(fast.min_distance, slow.min_distance) << n << " " << spread;
            EXPECT_EQ(fast.first, slow.first) << n << " " << spread;
            EXPECT_EQ(fast.second, slow.second) << n << " " << spread;
        }
    }
}

}  // namespace
}  // namespace maf::test
