// maf sweep and maf compare as a user runs them: real maf processes, the files they leave.

#include <gtest/gtest.h>

#include <csignal>
#include <fstream>
#include <map>
#include <set>

#include "support.hpp"

namespace maf::test {
namespace {

/// A sweep of swarm_20 (2 parameters x 2 values x 3 seeds), in `dir`.
std::filesystem::path write_sweep(const temp_dir& dir, const std::string& clock, double duration,
                                  const json& speeds = json::array({0.25, 0.35})) {
    json experiment = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    experiment["agents"][0]["count"] = 6;
    dir.write_json("swarm.json", experiment);
    return dir.write_json(
        "sweep.json",
        {{"experiment", "swarm.json"},
         {"parameters",
          {{"agents[0].params.config.max_vel", speeds}, {"agents[0].params.config.neighbour_amplitude", {-0.5, -3.0}}}},
         {"seeds", {1, 2, 3}},
         {"clock", clock},
         {"duration", duration}});
}

const std::string header =
    "run,agents[0].params.config.max_vel,agents[0].params.config.neighbour_amplitude,seed,status,wall_s,"
    "min_pair_distance_m,close_encounters,steps_outside_limits,mean_distance_to_poi_m,mean_path_length_m";

TEST(sweep, a_grid_runs_every_combination_and_seed_and_tabulates_them) {
    const temp_dir dir;
    const auto out = dir.path() / "out";
    const auto r = run_maf({"sweep", write_sweep(dir, "virtual", 5).string(), "--out", out.string(), "--jobs", "2"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto rows = csv_rows(out / "sweep.csv", header);
    ASSERT_EQ(rows.size(), 12U);
    std::set<std::string> seen;
    for (const auto& row : rows) {
        EXPECT_EQ(row[4], "ok") << row[0];
        EXPECT_FALSE(row[6].empty()) << "min pair distance of " << row[0];
        seen.insert(row[1] + "/" + row[2] + "/" + row[3]);
    }
    EXPECT_EQ(seen.size(), 12U) << "every combination with every seed";
    EXPECT_TRUE(std::filesystem::exists(out / "sweep.png"));
    // each run is a run directory of its own, with the parameters applied
    const json config = json::parse(read_file(out / "runs" / "c3-s2" / "config.json"));
    EXPECT_EQ(config["agents"][0]["params"]["config"]["max_vel"], 0.35);
    EXPECT_EQ(config["agents"][0]["params"]["config"]["neighbour_amplitude"], -3.0);
    EXPECT_EQ(config["run"]["seed"], 2);
    // the same seed gives the same figures: runs 0 and 12 of a rerun into another folder agree
    const auto again =
        run_maf({"sweep", (dir.path() / "sweep.json").string(), "--out", (dir.path() / "again").string()});
    ASSERT_EQ(again.exit_code, 0) << again.err;
    const auto rerun = csv_rows(dir.path() / "again" / "sweep.csv", header);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(std::vector<std::string>(rows[i].begin() + 6, rows[i].end()),
                  std::vector<std::string>(rerun[i].begin() + 6, rerun[i].end()));
    }
}

TEST(sweep, an_interrupted_sweep_resumes_and_skips_finished_runs) {
    const temp_dir dir;
    const auto out = dir.path() / "out";
    const auto file = write_sweep(dir, "realtime", 1);  // 12 runs of a second, 2 at a time
    const auto finished_runs = [&] {
        std::vector<std::filesystem::path> done;
        if (std::filesystem::exists(out / "runs")) {
            for (const auto& e : std::filesystem::directory_iterator(out / "runs")) {
                if (std::filesystem::exists(e.path() / "sweep_result.json")) {
                    done.push_back(e.path() / "sweep_result.json");
                }
            }
        }
        return done;
    };
    child_process first({maf_binary().string(), "sweep", file.string(), "--out", out.string(), "--jobs", "2"});
    // Two runs done, whichever they are: the two at a time may end in either order.
    ASSERT_TRUE(eventually([&] { return finished_runs().size() >= 2; }, std::chrono::seconds(30)));
    first.signal(SIGINT);
    const int status = first.wait(std::chrono::seconds(30));
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1) << first.err();
    EXPECT_NE(first.err().find("the same command resumes it"), std::string::npos) << first.err();
    const auto done = finished_runs();
    const std::size_t finished = done.size();
    ASSERT_GE(finished, 2U);
    ASSERT_LT(finished, 12U) << "interrupted before the end";
    // The runs cut short are "interrupted", not "failed", and the finished ones are "ok".
    std::map<std::string, std::size_t> statuses;
    for (const auto& row : csv_rows(out / "sweep.csv", header)) {
        ++statuses[row[4]];
    }
    EXPECT_EQ(statuses["ok"], finished);
    EXPECT_GE(statuses["interrupted"], 1U) << "the runs under way when Ctrl-C came";
    EXPECT_EQ(statuses.count("failed"), 0U) << first.err();
    const auto kept = std::filesystem::last_write_time(done.front());
    const auto second = run_maf({"sweep", file.string(), "--out", out.string(), "--jobs", "2"});
    ASSERT_EQ(second.exit_code, 0) << second.err;
    EXPECT_NE(second.err.find(std::to_string(12 - finished) + " to do, " + std::to_string(finished) + " already done"),
              std::string::npos)
        << second.err;
    EXPECT_EQ(std::filesystem::last_write_time(done.front()), kept) << "a finished run is not run again";
    EXPECT_EQ(csv_rows(out / "sweep.csv", header).size(), 12U);
}

TEST(sweep, a_second_sweep_into_the_same_folder_is_refused_while_the_first_runs) {
    const temp_dir dir;
    const auto out = dir.path() / "out";
    const auto file = write_sweep(dir, "realtime", 1);
    child_process first({maf_binary().string(), "sweep", file.string(), "--out", out.string(), "--jobs", "2"});
    ASSERT_TRUE(eventually([&] { return std::filesystem::exists(out / "runs" / "c0-s1.log"); }));
    const auto second = run_maf({"sweep", file.string(), "--out", out.string(), "--jobs", "2"});
    EXPECT_EQ(second.exit_code, 1) << second.err;
    EXPECT_NE(second.err.find("another maf sweep is running into " + out.string()), std::string::npos) << second.err;
    const int status = first.wait(std::chrono::seconds(60));
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << first.err();
    const auto rows = csv_rows(out / "sweep.csv", header);
    ASSERT_EQ(rows.size(), 12U);
    for (const auto& row : rows) {
        EXPECT_EQ(row[4], "ok") << row[0] << ": the second sweep touched nothing";
    }
    // Once the first has ended, the folder is free again: everything is done already.
    const auto again = run_maf({"sweep", file.string(), "--out", out.string()});
    EXPECT_EQ(again.exit_code, 0) << again.err;
    EXPECT_NE(again.err.find("0 to do, 12 already done"), std::string::npos) << again.err;
}

TEST(sweep, a_corrupt_copy_of_the_sweep_file_is_reported_as_corrupt) {
    const temp_dir dir;
    const auto out = dir.path() / "out";
    const auto file = write_sweep(dir, "virtual", 1);
    std::filesystem::create_directories(out);
    std::ofstream(out / "sweep.json") << R"({"experiment": "swarm.j)";
    const auto r = run_maf({"sweep", file.string(), "--out", out.string()});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find((out / "sweep.json").string() + " is corrupt"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("holds another sweep"), std::string::npos) << r.err;
    // The same sweep written with other spacing is the same sweep.
    std::ofstream(out / "sweep.json") << json::parse(read_file(file)).dump();
    EXPECT_EQ(run_maf({"sweep", file.string(), "--out", out.string()}).exit_code, 0);
}

TEST(sweep, a_failing_combination_is_reported_and_the_others_run) {
    const temp_dir dir;
    const auto out = dir.path() / "out";
    const auto file = write_sweep(dir, "virtual", 2, json::array({0.35, -1.0}));  // max_vel -1: a config error
    const auto r = run_maf({"sweep", file.string(), "--out", out.string()});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("agents[0].params.config.max_vel=-1.0"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("must be >= 0"), std::string::npos) << r.err;
    std::size_t ok = 0;
    std::size_t failed = 0;
    for (const auto& row : csv_rows(out / "sweep.csv", header)) {
        (row[4] == "ok" ? ok : failed) += 1;
        EXPECT_EQ(row[4] == "ok", row[1] == "0.35") << row[0];
    }
    EXPECT_EQ(ok, 6U);
    EXPECT_EQ(failed, 6U);
    const auto other = run_maf({"sweep", (dir.path() / "swarm.json").string(), "--out", out.string()});
    EXPECT_EQ(other.exit_code, 2) << "a sweep file is needed: " << other.err;
}

TEST(compare, the_command_compares_a_run_with_itself_and_with_another_seed) {
    const temp_dir dir;
    for (const auto* seed : {"1", "2"}) {
        const auto r = run_maf({"run", (source_dir() / "experiments" / "swarm_20.json").string(), "--duration", "5",
                                "--seed", seed, "--out", (dir.path() / seed).string()});
        ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    const auto same = run_maf({"compare", (dir.path() / "1").string(), (dir.path() / "1").string(), "--json"});
    ASSERT_EQ(same.exit_code, 0) << same.err;
    const json s = json::parse(same.out);
    EXPECT_EQ(s["offset_s"], 0.0);
    EXPECT_EQ(s["mean"]["rmse_m"], 0.0);
    const auto other = run_maf({"compare", (dir.path() / "1").string(), (dir.path() / "2").string(), "--max-offset",
                                "0", "--plot", (dir.path() / "overlay.png").string()});
    ASSERT_EQ(other.exit_code, 0) << other.err;
    EXPECT_NE(other.out.find("rmse_m"), std::string::npos) << other.out;
    EXPECT_NE(other.out.find("min_pair_distance_m"), std::string::npos) << other.out;
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "overlay.png"));
    const auto bad = run_maf({"compare", (dir.path() / "1").string(), (dir.path() / "2").string(), "--pair", "d0"});
    EXPECT_EQ(bad.exit_code, 2) << bad.err;
    const auto twice = run_maf({"compare", (dir.path() / "1").string(), (dir.path() / "2").string(), "--pair", "d0=d1",
                                "--pair", "d0=d2"});  // the second pair replaced the first
    EXPECT_EQ(twice.exit_code, 2) << twice.err;
    EXPECT_NE(twice.err.find("pair an agent twice"), std::string::npos) << twice.err;
    // Another swarm's ids, and a run that recorded nothing: each was a table of nothing and exit 0.
    std::filesystem::create_directories(dir.path() / "other");
    std::ofstream(dir.path() / "other" / "positions.csv") << "time_s,agent_id,x,y,z,action\n0.0,zz,0,0,0,STOP\n";
    std::filesystem::create_directories(dir.path() / "empty");
    std::ofstream(dir.path() / "empty" / "positions.csv") << "time_s,agent_id,x,y,z,action\n";
    for (const auto& [b, says] :
         {std::pair{"other", "no agent in common"}, std::pair{"empty", "no recorded positions"}}) {
        const auto r = run_maf({"compare", (dir.path() / "1").string(), (dir.path() / b).string()});
        EXPECT_EQ(r.exit_code, 1) << b << ": " << r.err;
        EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
    }
}

}  // namespace
}  // namespace maf::test
