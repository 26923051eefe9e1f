// The recording reader on a hand-made run, and its errors.

#include "record/recording.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "record/npy.hpp"
#include "run_files.hpp"

namespace maf::record {
namespace {

std::vector<frame> all_frames(const recording& r) {
    std::vector<frame> out;
    for_each_frame(r, [&](const frame& f) { out.push_back(f); });
    return out;
}

TEST(recording, reads_positions_points_limits_and_the_experiment_name) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    const recording r = read_recording(dir.path());
    EXPECT_EQ(r.experiment, "small");
    ASSERT_EQ(r.ids, (std::vector<std::string>{"A", "B"}));
    EXPECT_EQ(r.frame_count, 3U);
    const auto frames = all_frames(r);
    ASSERT_EQ(frames.size(), 3U);
    EXPECT_DOUBLE_EQ(frames[1].t, 0.1);
    ASSERT_EQ(frames[1].samples.size(), 2U);
    const auto& a = frames[1].samples[0];
    EXPECT_EQ(r.ids[a.agent], "A");
    EXPECT_DOUBLE_EQ(a.position.x, 0.3);
    EXPECT_DOUBLE_EQ(a.position.y, 0.4);
    EXPECT_EQ(a.action, "FRONT_LEFT");
    points_reader poi(r);
    std::vector<std::pair<double, std::vector<swarm::vec2>>> points;
    while (auto p = poi.next()) {
        points.push_back(std::move(*p));
    }
    ASSERT_EQ(points.size(), 3U);
    EXPECT_DOUBLE_EQ(points[2].second.at(0).x, 1);
    ASSERT_TRUE(r.limits.has_value());
    EXPECT_DOUBLE_EQ(r.limits->x_max, 1.5);
    EXPECT_TRUE(r.fields.empty());
}

TEST(recording, reads_the_points_of_a_3d_world_by_their_x_and_y) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    {
        std::ofstream out(dir.path() / "points_of_interest.csv");
        out << "time_s,index,x,y,z\n0.0,0,1,2,0.5\n0.1,0,1.5,2.5,0.7\n";
    }
    points_reader poi(read_recording(dir.path()));
    const auto first = poi.next();
    ASSERT_TRUE(first.has_value());
    EXPECT_DOUBLE_EQ(first->second.at(0).y, 2);
    const auto second = poi.next();
    ASSERT_TRUE(second.has_value());
    EXPECT_DOUBLE_EQ(second->second.at(0).x, 1.5);
    EXPECT_FALSE(poi.next().has_value());
}

TEST(recording, keeps_a_last_line_cut_short_out_but_refuses_a_bad_line_inside) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    std::ofstream(dir.path() / "positions.csv", std::ios::app) << "0.300,A,0.3";  // a killed run's last line
    EXPECT_EQ(all_frames(read_recording(dir.path())).size(), 3U);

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

TEST(recording, refuses_numbers_that_are_not_finite_and_shows_garbage_escaped) {
    const test::temp_dir dir;
    for (const std::string bad : {"inf", "nan", "1e999", "0x1p3", "\x1b[31mred"}) {
        std::ofstream(dir.path() / "positions.csv")
            << "time_s,agent_id,x,y,z,action\n0.0,A,0,0,0,STOP\n0.1,A," << bad << ",0,0,STOP\n0.2,A,0,0,0,STOP\n";
        try {
            static_cast<void>(read_recording(dir.path()));
            FAIL() << bad << " was read as a coordinate";
        } catch (const std::runtime_error& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find("positions.csv line 3: x"), std::string::npos) << what;
            EXPECT_EQ(what.find('\x1b'), std::string::npos) << "a control character reached the terminal";
        }
    }
    for (const auto* time : {"nan", "1e300", "-1"}) {
        std::ofstream(dir.path() / "positions.csv") << "time_s,agent_id,x,y,z,action\n" << time << ",A,0,0,0,STOP\n";
        EXPECT_THROW(static_cast<void>(read_recording(dir.path())), std::runtime_error) << time;
    }
    // Past 1e12 m the viewer's millimetres lose their exactness (1e308 overflowed them); a file whose times go
    // backwards holds two runs (its frames were mixed).
    for (const auto& [rows, says] :
         {std::pair{"0.0,A,1e308,0,0,STOP\n", "x 1e+308 is beyond 1e+12 m"},
          std::pair{"0.0,A,0,0,0,STOP\n0.5,A,0,0,0,STOP\n0.3,A,0,0,0,STOP\n", "line 4: time_s 0.3 comes after 0.5"}}) {
        std::ofstream(dir.path() / "positions.csv") << "time_s,agent_id,x,y,z,action\n" << rows;
        try {
            static_cast<void>(read_recording(dir.path()));
            ADD_FAILURE() << rows << " was read";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(printable(std::string(100, 'a')), std::string(40, 'a') + "...");
    EXPECT_EQ(printable("a\nb\xff"), "a\\x0ab\\xff");
}

TEST(recording, a_npy_whose_header_lies_is_refused_before_anything_is_allocated) {
    const test::temp_dir dir;
    const auto file = dir.path() / "A.npy";
    {
        npy_writer w(file, {84, 84});
        w.append(std::vector<float>(84 * 84, 1.0F));
    }
    int n = 0;
    EXPECT_EQ(read_npy_frame(file, 0, n).size(), 84U * 84U);
    std::string bytes = test::read_file(file);
    const auto shape = bytes.find("(1, 84, 84)");
    ASSERT_NE(shape, std::string::npos);
    for (const std::string lie : {"(999999999999, 84, 84)", "(1, 99999, 99999)", "(1, 0, 0)"}) {
        std::string lying = bytes;
        lying.replace(shape, 11, lie);
        std::ofstream(file, std::ios::binary) << lying;
        try {
            static_cast<void>(read_npy_frame(file, 0, n));
            FAIL() << lie << " was read";
        } catch (const std::runtime_error& e) {
            EXPECT_NE(std::string(e.what()).find("A.npy"), std::string::npos) << e.what();
        }
    }
}

TEST(recording, file_stems_keep_safe_characters_only) {
    EXPECT_EQ(file_stem("drone-1.a_b"), "drone-1.a_b");
    EXPECT_EQ(file_stem("udp://127.0.0.1:19850"), "udp___127.0.0.1_19850");
}

}  // namespace
}  // namespace maf::record
