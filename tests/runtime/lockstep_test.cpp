// Lock-step runs: the same ticks as `maf run --clock virtual`, stepped by the caller.

#include <gtest/gtest.h>

#include "builtins.hpp"
#include "runtime/lockstep.hpp"
#include "support.hpp"

namespace maf::test {
namespace {

json five_seconds_of(const std::string& experiment) {
    json config = json::parse(read_file(source_dir() / "experiments" / experiment));
    config["run"]["clock"] = "virtual";
    config["run"]["duration"] = 5;
    return config;
}

TEST(lockstep_run, records_what_maf_run_under_the_virtual_clock_records) {
    temp_dir dir;
    const auto file = dir.write_json("e.json", five_seconds_of("circle_around_center.json"));
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "run").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;

    registry reg;
    register_builtins(reg);
    const auto ex = load_experiment(five_seconds_of("circle_around_center.json"), file, {}, reg);
    lockstep_run run(ex, reg, {dir.path() / "lockstep", nullptr, nullptr, {}});
    int ticks = 0;
    while (run.step()) {
        ++ticks;
    }
    run.finish();
    EXPECT_EQ(ticks, 50);
    EXPECT_EQ(run.reason(), "duration reached");
    EXPECT_EQ(read_file(dir.path() / "lockstep" / "positions.csv"), read_file(dir.path() / "run" / "positions.csv"));
    EXPECT_EQ(read_file(dir.path() / "lockstep" / "fields" / "X.csv"),
              read_file(dir.path() / "run" / "fields" / "X.csv"));
}

TEST(lockstep_run, refuses_process_workers) {
    registry reg;
    register_builtins(reg);
    json config = five_seconds_of("circle_around_center.json");
    // The loader itself refuses Process workers under the virtual clock, or without a communicator that
    // crosses processes; the lock-step run refuses them before it connects to anything.
    config["run"]["clock"] = "realtime";
    config["communicators"] = json::array({{{"class_name", "RedisCommunicator"}}});
    config["agents"][1]["worker"] = "Process";
    const auto ex = load_experiment(config, "e.json", {}, reg);
    temp_dir dir;
    try {
        lockstep_run run(ex, reg, {dir.path(), nullptr, nullptr, {}});
        FAIL() << "a Process worker was accepted";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[1].worker");
    }
}

}  // namespace
}  // namespace maf::test
