// The recording reader on a hand-made run, and its errors.

#include "record/recording.hpp"

#include <gtest/gtest.h>

#include "run_files.hpp"

namespace maf::record {
namespace {

TEST(recording, reads_positions_points_limits_and_the_experiment_name) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    const recording r = read_recording(dir.path());
    EXPECT_EQ(r.experiment, "small");
    ASSERT_EQ(r.ids, (std::vector<std::string>{"A", "B"}));
    ASSERT_EQ(r.frames.size(), 3U);
    EXPECT_DOUBLE_EQ(r.frames[1].t, 0.1);
    ASSERT_EQ(r.frames[1].samples.size(), 2U);
    const auto& a = r.frames[1].samples[0];
    EXPECT_EQ(r.ids[a.agent], "A");
    EXPECT_DOUBLE_EQ(a.position.x, 0.3);
    EXPECT_DOUBLE_EQ(a.position.y, 0.4);
    EXPECT_EQ(a.action, "FRONT_LEFT");
    ASSERT_EQ(r.points.size(), 3U);
    EXPECT_DOUBLE_EQ(r.points[2].second.at(0).x, 1);
    ASSERT_TRUE(r.limits.has_value());
    EXPECT_DOUBLE_EQ(r.limits->x_max, 1.5);
    EXPECT_TRUE(r.fields.empty());
}

TEST(recording, keeps_a_last_line_cut_short_out_but_refuses_a_bad_line_inside) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    std::ofstream(dir.path() / "positions.csv", std::ios::app) << "0.300,A,0.3";  // a killed run's last line
    EXPECT_EQ(read_recording(dir.path()).frames.size(), 3U);

    std::ofstream(dir.path() / "positions.csv") << "time_s,agent_id,x,y,z,action\n0.0,A,0\n0.1,A,0,0,0,STOP\n";
    try {
        static_cast<void>(read_recording(dir.path()));
        FAIL() << "a short line inside the file was accepted";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("positions.csv line 2"), std::string::npos) << e.what();
    }
}

TEST(recording, names_the_file_that_is_missing_or_not_a_record) {
    const test::temp_dir dir;
    try {
        static_cast<void>(read_recording(dir.path()));
        FAIL() << "a directory without positions.csv was read";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("positions.csv"), std::string::npos) << e.what();
    }
    std::ofstream(dir.path() / "positions.csv") << "a,b,c\n";
    try {
        static_cast<void>(read_recording(dir.path()));
        FAIL() << "a CSV with another header was read";
    } catch (const std::runtime_error& e) {
        EXPECT_NE(std::string(e.what()).find("expected \"time_s,agent_id,x,y,z,action\""), std::string::npos)
            << e.what();
    }
}

TEST(recording, file_stems_keep_safe_characters_only) {
    EXPECT_EQ(file_stem("drone-1.a_b"), "drone-1.a_b");
    EXPECT_EQ(file_stem("udp://127.0.0.1:19850"), "udp___127.0.0.1_19850");
}

}  // namespace
}  // namespace maf::record
