// Scenario: the shipped Hello World experiment, end to end, on the embedded communicator.

#include <gtest/gtest.h>

#include <signal.h>
#include <regex>
#include <sstream>

#include "support.hpp"

namespace maf::test {
namespace {

const std::string experiment = (source_dir() / "experiments" / "hello_world.json").string();
const std::string paper_message =
    "[[HelloWorldController says hello 1] | [HelloWorldAgent says hello 1]] | [HelloWorldEnvironment says hello 2]";

std::vector<std::string> lines(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        out.push_back(line);
    }
    return out;
}

TEST(hello_world, virtual_clock_prints_and_records_the_paper_messages) {
    temp_dir dir;
    const auto r =
        run_maf({"run", experiment, "--clock", "virtual", "--duration", "4", "--out", (dir.path() / "r").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto printed = lines(r.out);
    // Steps at 0, 1, 2, 3 s; at 0 nothing was published yet, so the logger prints nothing.
    ASSERT_EQ(printed.size(), 3U) << r.out;
    EXPECT_EQ(printed[0], "[HelloWorldEnvironment says hello 1]");
    EXPECT_EQ(printed[1], paper_message);
    const auto rows = lines(read_file(dir.path() / "r" / "hello_world.csv"));
    ASSERT_EQ(rows.size(), 4U);
    EXPECT_EQ(rows[0], "time_s,environment,message");
    EXPECT_EQ(rows[2], "2.000,environments[0]," + paper_message);
    for (std::size_t i = 1; i < rows.size(); ++i) {
        EXPECT_EQ(rows[i].find(printed[i - 1]), rows[i].size() - printed[i - 1].size())
            << "printed and recorded differ";
    }
}

TEST(hello_world, same_config_and_seed_give_byte_identical_records_on_any_thread_count) {
    temp_dir dir;
    std::vector<std::string> records;
    for (const auto* threads : {"1", "2", "2"}) {
        const auto out = dir.path() / ("run-" + std::to_string(records.size()));
        const auto r = run_maf({"run", experiment, "--clock", "virtual", "--duration", "30", "--seed", "42",
                                "--threads", threads, "--out", out.string()});
        ASSERT_EQ(r.exit_code, 0) << r.err;
        records.push_back(read_file(out / "hello_world.csv"));
    }
    EXPECT_EQ(lines(records[0]).size(), 30U);  // a header and the steps at 1 ... 29 s
    EXPECT_EQ(records[0], records[1]);
    EXPECT_EQ(records[1], records[2]);
}

TEST(hello_world, a_paced_virtual_run_takes_its_simulated_time_and_records_the_same) {
    // --speed is for watching: 4 simulated seconds at speed 2 take 2 s (the last tick is due at 3 s, so at
    // least 1.5 s), and the records are those of the unpaced run.
    temp_dir dir;
    const auto start = std::chrono::steady_clock::now();
    const auto paced = run_maf({"run", experiment, "--clock", "virtual", "--duration", "4", "--speed", "2", "--out",
                                (dir.path() / "paced").string()});
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_EQ(paced.exit_code, 0) << paced.err;
    EXPECT_GE(took, 1.5) << "the paced run did not wait for its ticks";
    const auto fast =
        run_maf({"run", experiment, "--clock", "virtual", "--duration", "4", "--out", (dir.path() / "fast").string()});
    ASSERT_EQ(fast.exit_code, 0) << fast.err;
    EXPECT_EQ(read_file(dir.path() / "paced" / "hello_world.csv"), read_file(dir.path() / "fast" / "hello_world.csv"));
    const auto realtime = run_maf({"run", experiment, "--speed", "1", "--out", (dir.path() / "rt").string()});
    EXPECT_EQ(realtime.exit_code, 2);
    EXPECT_NE(realtime.err.find("run.speed: paces the virtual clock"), std::string::npos) << realtime.err;
    const auto hint = run_maf({"run", experiment, "--clock", "virtual", "--duration", "1", "--viewer-port", "0",
                               "--out", (dir.path() / "watched").string()});
    EXPECT_EQ(hint.exit_code, 0) << hint.err;
    EXPECT_NE(hint.err.find("add --speed 1 to watch it in real time"), std::string::npos) << hint.err;
}

TEST(hello_world, realtime_run_writes_a_complete_run_directory) {
    temp_dir dir;
    const auto r = run_maf({"run", experiment, "--duration", "2.5"}, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto parent = dir.path() / "runs" / "hello_world";
    ASSERT_TRUE(std::filesystem::is_directory(parent));
    const auto run = std::filesystem::directory_iterator(parent)->path();
    EXPECT_TRUE(std::regex_match(run.filename().string(), std::regex(R"(\d{4}-\d\d-\d\dT\d\d-\d\d-\d\d)")))
        << run.filename();
    for (const auto* f : {"config.json", "maf.log", "hello_world.csv", "summary.json"}) {
        EXPECT_TRUE(std::filesystem::exists(run / f)) << f;
    }
    const std::regex message(
        R"(\[\[HelloWorldController says hello \d+\] \| \[HelloWorldAgent says hello \d+\]\] \| \[HelloWorldEnvironment says hello \d+\])");
    const auto printed = lines(r.out);
    ASSERT_GE(printed.size(), 2U) << r.out;
    EXPECT_TRUE(std::regex_match(printed.back(), message)) << printed.back();
    const auto rows = lines(read_file(run / "hello_world.csv"));
    EXPECT_EQ(rows.size(), printed.size() + 1);

    // The resolved config runs again as it is.
    const auto again = run_maf({"validate", (run / "config.json").string()});
    EXPECT_EQ(again.exit_code, 0) << again.err;
    const auto summary = json::parse(read_file(run / "summary.json"));
    EXPECT_EQ(summary["reason"], "duration reached");
    ASSERT_EQ(summary["components"].size(), 3U);
    for (const auto& c : summary["components"]) {
        EXPECT_GE(c["steps"].get<int>(), 2) << c.dump();
        EXPECT_TRUE(c.contains("overruns"));
    }
    EXPECT_NE(r.err.find("overruns"), std::string::npos) << "overruns are reported at the end";
}

TEST(hello_world, sigint_stops_a_thread_run_cleanly_with_status_0) {
    temp_dir dir;
    child_process p({maf_binary().string(), "run", experiment, "--out", (dir.path() / "r").string()});
    ASSERT_TRUE(eventually([&] { return lines(read_file(dir.path() / "r" / "hello_world.csv")).size() >= 3; }));
    p.signal(SIGINT);
    const int status = p.wait(std::chrono::seconds(10));
    ASSERT_TRUE(WIFEXITED(status)) << status;
    EXPECT_EQ(WEXITSTATUS(status), 0) << p.err();
    EXPECT_NE(p.err().find("stop requested by Interrupt"), std::string::npos) << p.err();
    const auto summary = json::parse(read_file(dir.path() / "r" / "summary.json"));
    EXPECT_FALSE(summary["failed"].get<bool>());
}

}  // namespace
}  // namespace maf::test
