// The paper's three hypotheses, checked on full runs under the virtual clock: collision avoidance,
// boundary limits, gradient following. Each run is judged by `maf metrics`, as a researcher would.

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>

#include <cmath>
#include <fstream>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

json metrics_of(const std::filesystem::path& run) {
    const auto m = run_maf({"metrics", run.string()});
    EXPECT_EQ(m.exit_code, 0) << m.err;
    return json::parse(m.out);
}

std::filesystem::path run_experiment(const temp_dir& dir, const std::string& name, const std::string& tag,
                                     double duration = 150) {
    const auto out = dir.path() / tag;
    const auto r = run_maf({"run", (source_dir() / "experiments" / (name + ".json")).string(), "--clock", "virtual",
                            "--duration", std::to_string(duration), "--out", out.string()},
                           source_dir(), 300s);  // the shipped experiments name their models from there
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return out;
}

class circle_experiments : public ::testing::TestWithParam<std::string> {};

TEST_P(circle_experiments, hold_the_three_hypotheses_and_repeat_byte_for_byte) {
    temp_dir dir;
    const auto run = run_experiment(dir, GetParam(), "first");
    const auto m = metrics_of(run);
    ASSERT_EQ(m["agents"], 5);
    EXPECT_GE(m["steps"].get<int>(), 1400);
    // Collision avoidance.
    EXPECT_GE(m["min_pairwise_distance"]["distance_m"].get<double>(), 0.3) << m["min_pairwise_distance"].dump();
    // Boundary limits.
    EXPECT_EQ(m["steps_outside_limits"], 0);
    // Gradient following, for the agents that start on the points of interest.
    for (const auto* agent : {"A", "B", "C", "D"}) {
        const auto& a = m["per_agent"][agent];
        EXPECT_LE(a["mean_distance_to_nearest_poi_m"].get<double>(), 0.25) << agent << ": " << a.dump();
        EXPECT_GT(a["path_length_m"].get<double>(), 30) << agent << ": " << a.dump();
    }
    // Reproducible.
    const auto again = run_experiment(dir, GetParam(), "second");
    for (const auto* file : {"positions.csv", "points_of_interest.csv", "fields/X.npy", "fields/X.csv"}) {
        EXPECT_EQ(read_file(run / file), read_file(again / file)) << file;
    }
}

INSTANTIATE_TEST_SUITE_P(paper, circle_experiments, ::testing::Values("circle_around_center", "circle_spin"));
// The shipped models: the Double DQN's Q-network, and TD3's actor (continuous actions with variable speed).
INSTANTIATE_TEST_SUITE_P(learned, circle_experiments,
                         ::testing::Values("circle_around_center_dqn", "circle_around_center_td3"));

/// The continuous hill climber (GradientController, continuous actions with variable speed) in the paper's
/// experiments and the 3D ones, its drones as fast as the discrete climber's diagonals (max_vel 0.5).
class gradient_experiments : public ::testing::TestWithParam<std::pair<std::string, std::string>> {};

TEST_P(gradient_experiments, hold_the_three_hypotheses_with_variable_speed) {
    const auto& [name, followers] = GetParam();
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / (name + ".json")));
    for (auto& a : config["agents"]) {
        a["params"]["controller"] = {{"class_name", "GradientController"}};
        a["params"]["config"]["max_vel"] = 0.5;
    }
    config["run"]["clock"] = "virtual";
    config["run"]["duration"] = 150;
    const auto out = dir.path() / "r";
    const auto r = run_maf({"run", dir.write_json("gradient.json", config).string(), "--out", out.string()}, {}, 300s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto m = metrics_of(out);
    EXPECT_GE(m["min_pairwise_distance"]["distance_m"].get<double>(), 0.3) << m["min_pairwise_distance"].dump();
    EXPECT_EQ(m["steps_outside_limits"], 0);
    for (const char agent : followers) {
        const auto& a = m["per_agent"][std::string(1, agent)];
        EXPECT_LE(a["mean_distance_to_nearest_poi_m"].get<double>(), 0.25) << agent << ": " << a.dump();
        EXPECT_GT(a["path_length_m"].get<double>(), 25) << agent << ": " << a.dump();
    }
    // The speeds it flew are in velocities.csv: variable, and never past max_vel.
    const auto rows = csv_rows(out / "velocities.csv", "time_s,agent_id,vx,vy,vz");
    ASSERT_GT(rows.size(), 1000U);
    double slowest = 1e9;
    double fastest = 0;
    for (const auto& row : rows) {
        const double v = std::hypot(std::stod(row[2]), std::stod(row[3]), std::stod(row[4]));
        slowest = std::min(slowest, v);
        fastest = std::max(fastest, v);
    }
    EXPECT_LE(fastest, 0.5 + 1e-6);
    EXPECT_LT(slowest, 0.5 * fastest) << "the speed varies";
}

INSTANTIATE_TEST_SUITE_P(continuous, gradient_experiments,
                         ::testing::Values(std::pair<std::string, std::string>{"circle_around_center", "ABCD"},
                                           std::pair<std::string, std::string>{"circle_spin", "ABCD"},
                                           std::pair<std::string, std::string>{"circle_around_center_3d", "ABCD"},
                                           std::pair<std::string, std::string>{"helix_3d", "ABCDEF"}));

TEST(boundary_limits, a_hill_climber_near_a_wall_never_crosses_it_for_a_point_beyond) {
    temp_dir dir;
    // A point of interest 0.2 m beyond the x_min wall, the agent 0.1 m inside it.
    const json config = {
        {"run", {{"clock", "virtual"}, {"duration", 60}}},
        {"environments",
         json::array({{{"class_name", "FieldModulationEnvironment"},
                       {"params",
                        {{"config",
                          {{"space_limit", {{"x_min", -2.5}, {"x_max", 1.5}, {"y_min", -1.0}, {"y_max", 2.0}}},
                           {"modulations", json::array({{{"x", -2.7}, {"y", 0.5}}})}}}}}}})},
        {"agents", json::array({{{"class_name", "VirtualDrone2D"},
                                 {"params",
                                  {{"config", {{"agent_id", "W"}, {"initial_position", {{"x", -2.4}, {"y", 0.5}}}}},
                                   {"controller", {{"class_name", "HillClimbingController"}}}}}}})},
        {"log_handlers", json::array({{{"class_name", "PositionLogger"}}})}};
    const auto file = dir.write_json("wall.json", config);
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "r").string()}, {}, 120s);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto m = metrics_of(dir.path() / "r");
    EXPECT_EQ(m["steps_outside_limits"], 0);
    EXPECT_GE(m["steps"].get<int>(), 500);
}

TEST(records, numpy_and_the_csv_module_read_them_without_custom_code) {
    temp_dir dir;
    const auto run = run_experiment(dir, "circle_spin", "r", 5);
    const std::string script =
        "import csv, numpy as np, sys\n"
        "d = sys.argv[1]\n"
        "f = np.load(d + '/fields/X.npy')\n"
        "rows = list(csv.DictReader(open(d + '/positions.csv')))\n"
        "idx = list(csv.DictReader(open(d + '/fields/X.csv')))\n"
        "pos = np.genfromtxt(d + '/positions.csv', delimiter=',', names=True, dtype=None, encoding='utf-8')\n"
        "assert f.dtype == np.float32 and f.shape[1:] == (84, 84), f.shape\n"
        "assert f.shape[0] == len(idx), (f.shape, len(idx))\n"
        "assert len(rows) == len(pos) == 5 * 49, len(rows)  # steps at 0.1 .. 4.9 s: nothing is published before\n"
        "assert set(r['agent_id'] for r in rows) == set('ABCDX')\n"
        "assert float(f.min()) >= -2 and float(f.max()) <= 5\n"
        "print('ok', f.shape[0])\n";
    const auto script_file = dir.path() / "read.py";
    std::ofstream(script_file) << script;
    child_process p({"/usr/bin/python3", script_file.string(), run.string()});
    const int status = p.wait(60s);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << p.out() << p.err();
    EXPECT_NE(p.out().find("ok 49"), std::string::npos) << p.out() << p.err();
}

TEST(records, a_field_logger_for_an_unknown_agent_says_so) {
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "circle_spin.json"));
    config["log_handlers"][1]["params"]["config"]["agent_id"] = "Z";
    const auto file = dir.write_json("typo.json", config);
    const auto r =
        run_maf({"run", file.string(), "--clock", "virtual", "--duration", "2", "--out", (dir.path() / "r").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("recorded no field: agent \"Z\" never published one"), std::string::npos) << r.err;
}

TEST(records, a_killed_run_keeps_readable_records) {
    temp_dir dir;
    child_process p({maf_binary().string(), "run", (source_dir() / "experiments" / "circle_spin.json").string(),
                     "--out", (dir.path() / "r").string()});
    const auto npy = dir.path() / "r" / "fields" / "X.npy";
    ASSERT_TRUE(eventually(
        [&] { return std::filesystem::exists(npy) && std::filesystem::file_size(npy) > 128 + 20 * 84 * 84 * 4; }, 20s));
    p.signal(SIGKILL);
    static_cast<void>(p.wait());
    const auto script_file = dir.path() / "read.py";
    std::ofstream(script_file) << "import numpy as np, sys\n"
                                  "f = np.load(sys.argv[1] + '/fields/X.npy')\n"
                                  "p = np.genfromtxt(sys.argv[1] + '/positions.csv', delimiter=',', names=True, "
                                  "dtype=None, encoding='utf-8')\n"
                                  "assert f.shape[0] >= 20 and len(p) >= 100\n"
                                  "print('ok')\n";
    child_process reader({"/usr/bin/python3", script_file.string(), (dir.path() / "r").string()});
    const int status = reader.wait(60s);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << reader.out() << reader.err();
}

}  // namespace
}  // namespace maf::test
