// maf metrics and maf plot on a run too big to hold: 10,000 drones over 300 steps, a 130 MB positions.csv,
// read in bounded memory. Labelled `scale`: not run under the sanitizers, whose allocators keep what is freed.

#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <tuple>

#include <fmt/format.h>
#include <sys/resource.h>

#include "support.hpp"

namespace maf::test {
namespace {

/// The largest resident set of any child this process has waited for, in MiB.
double children_max_rss_mib() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return static_cast<double>(u.ru_maxrss) / 1024;  // kilobytes on Linux
}

TEST(big_runs, metrics_and_plot_read_them_in_the_memory_of_a_frame) {
    const temp_dir dir;
    const auto small = dir.path() / "small";
    const auto big = dir.path() / "big";
    for (const auto& [run, agents, frames] : {std::tuple{small, 2, 2}, std::tuple{big, 10000, 300}}) {
        std::filesystem::create_directories(run);
        std::ofstream(run / "summary.json") << R"({"finished": true, "failed": false})";
        std::ofstream out(run / "positions.csv");
        out << "time_s,agent_id,x,y,z,action\n";
        std::string rows;
        for (int k = 0; k < frames; ++k) {  // a slow swarm on a 200 x 100 grid, 5 cm apart
            rows.clear();
            for (int i = 0; i < agents; ++i) {
                rows += fmt::format("{:.3f},drone-{},{:.6f},{:.6f},0.5,FRONT\n", 0.1 * k, i,
                                    0.05 * (i % 200) + 0.001 * k, 0.05 * (i / 200));
            }
            out << rows;
        }
    }
    ASSERT_EQ(run_maf({"metrics", small.string()}).exit_code, 0);
    const double baseline = children_max_rss_mib();
    const double file_mib = static_cast<double>(std::filesystem::file_size(big / "positions.csv")) / (1 << 20);
    const auto m = run_maf({"metrics", big.string()}, {}, std::chrono::minutes(5));
    ASSERT_EQ(m.exit_code, 0) << m.err;
    EXPECT_EQ(json::parse(m.out)["steps"], 300);
    const auto p = run_maf({"plot", big.string()}, {}, std::chrono::minutes(5));
    ASSERT_EQ(p.exit_code, 0) << p.err;
    const double grown = children_max_rss_mib() - baseline;
    // Reading the whole file into memory took about 8 times its size; what stays is the figure (the SVG of
    // 10,000 paths is about 40 MiB) and a frame.
    EXPECT_LT(grown, file_mib / 2) << "metrics or plot of a " << file_mib << " MiB positions.csv took " << grown
                                   << " MiB more than of a tiny one";
    std::cout << "positions.csv " << file_mib << " MiB: metrics and plot took at most " << grown
              << " MiB more than for a tiny run\n";
}

}  // namespace
}  // namespace maf::test
