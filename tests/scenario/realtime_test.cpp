// A swarm in real time steps as a cohort: no period skipped on an idle machine, and the same records as the
// virtual clock gives for the same experiment and seed.

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

/// 3,000 decision-only hill climbers at 2 per m^2 with a point of interest per m^2; the environment, the
/// drones and the position logger all at the default 100 ms.
json swarm(unsigned drones) {
    const double half = std::sqrt(drones / 2.0) / 2;
    const json area{{"x_min", -half}, {"x_max", half}, {"y_min", -half}, {"y_max", half}};
    json points = area;
    points["count"] = drones / 2;
    points["seed"] = 1;
    json start = area;
    start["seed"] = 2;
    return {{"run", {{"name", "realtime_cohort"}, {"seed", 7}}},
            {"environments",
             {{{"class_name", "FieldModulationEnvironment"},
               {"params", {{"config", {{"space_limit", area}, {"modulations", {{"uniform", points}}}}}}}}}},
            {"agents",
             {{{"class_name", "VirtualDrone2D"},
               {"count", drones},
               {"params",
                {{"config",
                  {{"agent_id", "d{i}"},
                   {"initial_position", {{"uniform", start}}},
                   {"record_field", false},
                   {"publish_field", false}}},
                 {"controller", {{"class_name", "HillClimbingController"}}}}}}}},
            {"log_handlers", {{{"class_name", "PositionLogger"}}}}};
}

/// The rows of positions.csv by time stamp, each without its time.
std::map<std::string, std::vector<std::string>> rows_by_time(const std::filesystem::path& run) {
    std::map<std::string, std::vector<std::string>> out;
    for (auto& row : csv_rows(run / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        out[row[0]].push_back(fmt::format("{}", fmt::join(row.begin() + 1, row.end(), ",")));
    }
    return out;
}

TEST(realtime, a_swarm_steps_as_a_cohort_and_records_what_the_virtual_clock_records) {
    temp_dir dir;
    const auto config = dir.write_json("swarm.json", swarm(3000));
    const auto realtime = dir.path() / "realtime";
    const auto r = run_maf({"run", config.string(), "--duration", "3", "--out", realtime.string()}, {}, 120s);
    ASSERT_EQ(r.exit_code, 0) << r.err;

    // What the runtime counted: on an idle machine every period of every component was stepped, and none
    // late (a step that sees states more than one period old is a step after a skipped period).
    const json summary = json::parse(read_file(realtime / "summary.json"));
    ASSERT_EQ(summary["components"].size(), 3002U);
    for (const auto& c : summary["components"]) {
        EXPECT_EQ(c["skipped"], 0) << c.dump();
        EXPECT_EQ(c["overruns"], 0) << c.dump();
        EXPECT_GE(c["steps"].get<int>(), 29) << c.dump();
    }

    // What each drone saw: the same ticks under the virtual clock, where a step sees exactly the states of the
    // tick before it, give the same rows. Any state older or newer than one period would move a drone elsewhere.
    const auto virtual_run = dir.path() / "virtual";
    const auto v = run_maf(
        {"run", config.string(), "--clock", "virtual", "--duration", "3", "--out", virtual_run.string()}, {}, 120s);
    ASSERT_EQ(v.exit_code, 0) << v.err;
    const auto expected = rows_by_time(virtual_run);
    const auto got = rows_by_time(realtime);
    ASSERT_EQ(expected.size(), 29U);  // 0.1 to 2.9 s: at 0 no drone has published yet
    ASSERT_GE(got.size(), expected.size());
    std::size_t moved = 0;
    for (const auto& [time, rows] : expected) {
        ASSERT_EQ(got.count(time), 1U) << time;
        EXPECT_EQ(got.at(time), rows) << "at " << time << " s";
        for (std::size_t i = 0; i < rows.size(); ++i) {
            moved += rows[i] != expected.begin()->second[i] ? 1 : 0;
        }
    }
    EXPECT_GT(moved, 3000U);  // the swarm moved: equal records are not a swarm standing still
}

}  // namespace
}  // namespace maf::test
