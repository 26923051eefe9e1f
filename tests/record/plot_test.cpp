// maf plot's figures of a small run: what it writes, and a corrupt field record costing its own figure only.

#include "record/plot.hpp"

#include <gtest/gtest.h>

#include "record/npy.hpp"
#include "run_files.hpp"

namespace maf::record {
namespace {

void write_fields(const std::filesystem::path& dir, const std::string& stem) {
    std::filesystem::create_directories(dir / "fields");
    npy_writer w(dir / "fields" / (stem + ".npy"), {84, 84});
    std::ofstream index(dir / "fields" / (stem + ".csv"));
    index << "frame,time_s,action\n";
    for (int k = 0; k < 3; ++k) {
        w.append(std::vector<float>(84 * 84, static_cast<float>(k)));
        index << k << ',' << 0.1 * k << ",STOP\n";
    }
}

TEST(plot, a_corrupt_npy_costs_its_own_figure_and_the_rest_are_drawn) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    write_fields(dir.path(), "A");
    write_fields(dir.path(), "B");
    // A .npy preamble, then a header of 16 bytes that is no header (and would clear a terminal).
    std::ofstream(dir.path() / "fields" / "B.npy", std::ios::binary)
        << std::string("\x93NUMPY\x01\x00\x10\x00", 10) << "\x1b[2J garbage!!!";
    const auto out = dir.path() / "figures";
    const auto figures = plot_run(read_recording(dir.path()), out);
    for (const auto* name : {"trajectories.png", "trajectories.svg", "fields_A.png"}) {
        EXPECT_TRUE(std::filesystem::file_size(out / name) > 1000) << name;
    }
    EXPECT_FALSE(std::filesystem::exists(out / "fields_B.png"));
    ASSERT_EQ(figures["skipped"].size(), 1U) << figures;
    EXPECT_NE(figures["skipped"][0]["file"].get<std::string>().find("B.npy"), std::string::npos);
    EXPECT_EQ(figures["skipped"][0]["reason"].get<std::string>().find('\x1b'), std::string::npos)
        << "the file's bytes are shown escaped";
}

TEST(plot, figures_replace_symbolic_links_at_their_names_and_never_write_through_them) {
    const test::temp_dir dir;
    test::write_small_run(dir.path());
    const auto out = dir.path() / "figures";
    std::filesystem::create_directories(out);
    const auto target = dir.path() / "precious.txt";
    std::ofstream(target) << "keep me";
    for (const auto* name : {"trajectories.png", "trajectories.svg"}) {  // cairo wrote through them to the target
        std::filesystem::create_symlink(target, out / name);
    }
    static_cast<void>(plot_run(read_recording(dir.path()), out));
    EXPECT_EQ(test::read_file(target), "keep me");
    for (const auto* name : {"trajectories.png", "trajectories.svg"}) {
        EXPECT_FALSE(std::filesystem::is_symlink(out / name)) << name;
        EXPECT_GT(std::filesystem::file_size(out / name), 1000U) << name;
    }
}

TEST(plot, a_swarm_past_10000_agents_gets_a_png_and_no_svg) {
    const test::temp_dir dir;
    std::ofstream csv(dir.path() / "positions.csv");
    csv << "time_s,agent_id,x,y,z,action\n";
    for (int i = 0; i <= 10000; ++i) {  // cairo's SVG of 2 million agents took 7.2 GB, then failed
        csv << "0.0,a" << i << ',' << i % 100 << ',' << i / 100 << ",0,STOP\n";
    }
    csv.close();
    const auto out = dir.path() / "figures";
    const auto figures = plot_run(read_recording(dir.path()), out);
    EXPECT_GT(std::filesystem::file_size(out / "trajectories.png"), 1000U);
    EXPECT_FALSE(std::filesystem::exists(out / "trajectories.svg"));
    ASSERT_EQ(figures["skipped"].size(), 1U) << figures;
    EXPECT_NE(figures["skipped"][0]["reason"].get<std::string>().find("10001 agents"), std::string::npos)
        << figures["skipped"];
}

}  // namespace
}  // namespace maf::record
