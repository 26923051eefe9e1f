// A drone controller from a plugin, written against the public swarm SDK only (examples/plugin), flies the
// built-in VirtualDrone2D.

#include <gtest/gtest.h>

#include <cmath>

#include "support.hpp"

namespace maf::test {
namespace {

TEST(plugin_drone_controller, flies_virtual_drones_home) {
    const temp_dir dir;
    const auto homing = [](double x, double y) {
        return json{{"class_name", "HomingController"}, {"params", {{"config", {{"home", {{"x", x}, {"y", y}}}}}}}};
    };
    const json config = {
        {"run", {{"name", "homing"}}},
        {"plugins", json::array({example_plugin().string()})},
        {"agents", json::array({{{"class_name", "VirtualDrone2D"},
                                 {"params",
                                  {{"config", {{"agent_id", "a"}, {"initial_position", {{"x", 1.0}, {"y", 1.0}}}}},
                                   {"controller", homing(0, 0)}}}},
                                {{"class_name", "VirtualDrone2D"},
                                 {"params",
                                  {{"config", {{"agent_id", "b"}, {"initial_position", {{"x", -1.0}, {"y", 0.0}}}}},
                                   {"controller", homing(-1, 1.5)}}}}})},
        {"log_handlers", json::array({{{"class_name", "PositionLogger"}}})}};
    const auto run = dir.path() / "run";
    const auto r = run_maf({"run", dir.write_json("homing.json", config).string(), "--clock", "virtual", "--duration",
                            "10", "--out", run.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::map<std::string, std::pair<double, double>> last;
    std::set<std::string> actions;
    for (const auto& row : csv_rows(run / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        last[row[1]] = {std::stod(row[2]), std::stod(row[3])};
        actions.insert(row[5]);
    }
    ASSERT_EQ(last.size(), 2U);
    // From 1.41 m and 1.5 m away at 0.35 m/s, both are home (within the controller's 5 cm) after 10 s.
    EXPECT_LT(std::hypot(last["a"].first, last["a"].second), 0.05);
    EXPECT_LT(std::hypot(last["b"].first + 1, last["b"].second - 1.5), 0.05);
    EXPECT_TRUE(actions.count("BACK_RIGHT") == 1 && actions.count("LEFT") == 1 && actions.count("STOP") == 1)
        << "a flies the diagonal, b flies along y, both stop";
}

TEST(plugin_drone_controller, the_shipped_homing_experiment_brings_every_drone_home) {
    // experiments/homing_plugin.json as written, but for where this build put the plugin.
    const temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "homing_plugin.json"));
    ASSERT_EQ(config["plugins"], json::array({"../build/release/examples/plugin/libmaf_example_plugin.so"}));
    config["plugins"][0] = example_plugin().string();
    const auto run = dir.path() / "run";
    const auto r = run_maf({"run", dir.write_json("homing_plugin.json", config).string(), "--out", run.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::map<std::string, std::pair<double, double>> last;
    for (const auto& row : csv_rows(run / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        last[row[1]] = {std::stod(row[2]), std::stod(row[3])};
    }
    ASSERT_EQ(last.size(), 5U);
    for (const auto& [id, at] : last) {  // at most 4.3 m from home at 0.35 m/s: home well within its 20 s
        EXPECT_LT(std::hypot(at.first - 1.0, at.second + 1.0), 0.05) << id;
    }
}

// The test plugin's MinimalCommunicator implements only what docs/plugins.md asks (publish, read, the stop):
// the runtime stages the virtual clock's ticks, so the run records what it records on MemoryCommunicator.
TEST(plugin_communicator, records_what_the_memory_communicator_records_under_the_virtual_clock) {
    const temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "circle_around_center.json"));
    const auto memory = dir.path() / "memory";
    const auto plugin = dir.path() / "plugin";
    const auto run = [&](const json& c, const std::filesystem::path& out) {
        return run_maf({"run", dir.write_json(out.filename().string() + ".json", c).string(), "--clock", "virtual",
                        "--duration", "10", "--out", out.string()});
    };
    auto r = run(config, memory);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    config["plugins"] = json::array({MAF_TEST_COMPONENTS});
    config["communicators"] = json::array({{{"class_name", "MinimalCommunicator"}}});
    r = run(config, plugin);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto positions = read_file(plugin / "positions.csv");
    EXPECT_GT(std::count(positions.begin(), positions.end(), '\n'), 100);
    EXPECT_EQ(positions, read_file(memory / "positions.csv"));
    EXPECT_EQ(read_file(plugin / "fields" / "X.csv"), read_file(memory / "fields" / "X.csv"));
}

}  // namespace
}  // namespace maf::test
