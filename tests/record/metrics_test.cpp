// `maf metrics` figures on a hand-made run whose answers are known.

#include "record/metrics.hpp"

#include <gtest/gtest.h>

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
