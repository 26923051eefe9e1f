// maf compare's figures on runs whose gap is known.

#include "record/compare.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <fstream>

#include "record/recording.hpp"
#include "support.hpp"

namespace maf::test {
namespace {

/// A run of two agents on circles (and a still third), sampled every 0.1 s for 20 s; times shifted by `shift`.
void write_circles(const std::filesystem::path& dir, double shift, double radius_b = 1.0) {
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "config.json") << R"({"run": {"name": "circles"}})";
    std::ofstream out(dir / "positions.csv");
    out << "time_s,agent_id,x,y,z,action\n";
    for (int k = 0; k < 200; ++k) {
        const double t = 0.1 * k;
        out << fmt::format("{:.3f},A,{:.6f},{:.6f},0.5,STOP\n", t + shift, std::cos(0.7 * t), std::sin(0.7 * t));
        out << fmt::format("{:.3f},B,{:.6f},{:.6f},0.5,STOP\n", t + shift, 3 + radius_b * std::cos(0.4 * t),
                           radius_b * std::sin(0.4 * t));
        out << fmt::format("{:.3f},C,-2,-2,0.5,STOP\n", t + shift);
    }
}

TEST(compare, a_run_against_itself_is_zero) {
    const temp_dir dir;
    write_circles(dir.path() / "a", 0);
    const json c = record::compare_runs(dir.path() / "a", dir.path() / "a", 5, {}, {});
    EXPECT_EQ(c["offset_s"], 0.0);
    for (const auto* key : {"rmse_m", "max_error_m", "dtw_m", "frechet_m"}) {
        EXPECT_EQ(c["mean"][key], 0.0) << key;
    }
    EXPECT_EQ(c["agents"]["A"]["samples"], 200);
    EXPECT_EQ(c["swarm"]["min_pair_distance_m"]["difference"], 0.0);
}

TEST(compare, a_run_shifted_in_time_shows_its_offset_and_no_gap_once_aligned) {
    const temp_dir dir;
    write_circles(dir.path() / "a", 0);
    write_circles(dir.path() / "b", 0.7);
    const json c = record::compare_runs(dir.path() / "a", dir.path() / "b", 5, {}, dir.path() / "overlay.png");
    EXPECT_NEAR(c["offset_s"].get<double>(), 0.7, 1e-9);
    EXPECT_LT(c["mean"]["rmse_m"].get<double>(), 1e-6);
    EXPECT_EQ(c["agents"]["A"]["samples"], 200) << "every sample of A has its time in B";
    EXPECT_GT(std::filesystem::file_size(dir.path() / "overlay.png"), 10000U);
    // without the alignment the gap is the shift's: A moves 0.7 rad/s on a unit circle
    const json unaligned = record::compare_tracks(record::tracks_of(record::read_recording(dir.path() / "a")),
                                                  record::tracks_of(record::read_recording(dir.path() / "b")), 0);
    EXPECT_NEAR(unaligned["A"]["rmse_m"].get<double>(), 2 * std::sin(0.7 * 0.7 / 2), 1e-3);
}

TEST(compare, a_larger_circle_has_the_radius_difference_as_its_error) {
    const temp_dir dir;
    write_circles(dir.path() / "a", 0);
    write_circles(dir.path() / "b", 0, 1.25);
    const json c = record::compare_runs(dir.path() / "a", dir.path() / "b", 0, {}, {});
    EXPECT_NEAR(c["agents"]["B"]["rmse_m"].get<double>(), 0.25, 1e-6);
    EXPECT_NEAR(c["agents"]["B"]["max_error_m"].get<double>(), 0.25, 1e-6);
    EXPECT_NEAR(c["agents"]["B"]["frechet_m"].get<double>(), 0.25, 1e-6);
    EXPECT_LE(c["agents"]["B"]["dtw_m"].get<double>(), 0.25 + 1e-6);
    EXPECT_EQ(c["agents"]["A"]["rmse_m"], 0.0);
}

TEST(compare, frechet_and_dtw_of_small_polylines_are_the_hand_computed_ones) {
    const std::vector<swarm::vec2> a{{0, 0}, {1, 0}, {2, 0}};
    const std::vector<swarm::vec2> b{{0, 1}, {2, 1}};
    EXPECT_DOUBLE_EQ(record::frechet_distance(a, b), std::sqrt(2.0));  // (1, 0) must pair with an end of b
    // best warping: (a0,b0) 1, (a1,b0) sqrt 2, (a2,b1) 1: mean (2 + sqrt 2) / 3
    EXPECT_DOUBLE_EQ(record::dtw_distance(a, b), (2 + std::sqrt(2.0)) / 3);
}

TEST(compare, agents_are_paired_across_ids_and_unknown_pairs_are_refused) {
    const temp_dir dir;
    write_circles(dir.path() / "a", 0);
    write_circles(dir.path() / "b", 0);
    const json crossed = record::compare_runs(dir.path() / "a", dir.path() / "b", 0, {{"A", "B"}}, {});
    EXPECT_GT(crossed["agents"]["A"]["rmse_m"].get<double>(), 1.0) << "A against B's circle";
    EXPECT_FALSE(crossed["agents"].contains("B"));
    EXPECT_THROW(static_cast<void>(record::compare_runs(dir.path() / "a", dir.path() / "b", 0, {{"A", "Z"}}, {})),
                 std::runtime_error);
}

}  // namespace
}  // namespace maf::test
