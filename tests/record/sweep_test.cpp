// The pure parts of maf sweep: JSON paths, the grid, the runs, the table.

#include <gtest/gtest.h>

#include <fstream>

#include <fmt/format.h>

#include "maf/config.hpp"
#include "record/sweep.hpp"
#include "support.hpp"

namespace maf::test {
namespace {

json experiment() {
    return json::parse(R"({"agents": [{"class_name": "VirtualDrone2D", "params": {"config": {"delay": 100}}},
                                      {"class_name": "VirtualDrone2D", "params": {"config": {"delay": 100}}}],
                           "environments": [{"class_name": "FieldModulationEnvironment",
                                             "params": {"config": {"theta": 2.5}}}]})");
}

TEST(sweep, json_paths_set_a_value_one_element_or_every_element) {
    json doc = experiment();
    record::set_json_path(doc, "agents[1].params.config.delay", 50);
    EXPECT_EQ(doc["agents"][0]["params"]["config"]["delay"], 100);
    EXPECT_EQ(doc["agents"][1]["params"]["config"]["delay"], 50);
    record::set_json_path(doc, "agents[*].params.config.max_vel", 0.5);  // a new last key is allowed
    EXPECT_EQ(doc["agents"][0]["params"]["config"]["max_vel"], 0.5);
    EXPECT_EQ(doc["agents"][1]["params"]["config"]["max_vel"], 0.5);
    EXPECT_THROW(record::set_json_path(doc, "agents[2].params.config.delay", 1), config_error);
    EXPECT_THROW(record::set_json_path(doc, "agent[0].params.config.delay", 1), config_error);
    EXPECT_THROW(record::set_json_path(doc, "agents[0].parameters.config.delay", 1), config_error);
    EXPECT_THROW(record::set_json_path(doc, "agents[x].params", 1), config_error);
}

TEST(sweep, a_grid_of_two_parameters_and_three_seeds_gives_twelve_runs) {
    const temp_dir dir;
    dir.write_json("experiment.json", experiment());
    const auto file = dir.write_json("grid.json", json::parse(R"({"experiment": "experiment.json",
        "parameters": {"agents[*].params.config.delay": [50, 100],
                       "environments[0].params.config.theta": {"from": 1, "to": 2, "step": 1}},
        "seeds": [4, 5, 6], "duration": 3})"));
    const auto s = record::read_sweep(file);
    ASSERT_EQ(s.parameters.size(), 2U);
    ASSERT_EQ(s.combinations.size(), 4U);
    const auto runs = record::sweep_runs(s);
    ASSERT_EQ(runs.size(), 12U);
    EXPECT_EQ(runs[0].name, "c0-s4");
    EXPECT_EQ(runs[11].name, "c3-s6");
    const json last = record::sweep_experiment(s, 3);
    EXPECT_EQ(last["agents"][1]["params"]["config"]["delay"], 100);
    EXPECT_EQ(last["environments"][0]["params"]["config"]["theta"], 2.0);
    std::vector<record::sweep_result> results;
    for (const auto& r : runs) {
        results.push_back({r, r.seed != 5, r.seed == 5 ? "boom" : "", 0.5,
                           json::parse(R"({"per_agent": {"A": {"path_length_m": 2, "mean_distance_to_nearest_poi_m": 1},
                                                          "B": {"path_length_m": 4, "mean_distance_to_nearest_poi_m": null}},
                                           "min_pairwise_distance": {"distance_m": 0.25},
                                           "close_encounters": {"count": 3}, "steps_outside_limits": 0})")});
    }
    record::write_sweep_csv(dir.path() / "sweep.csv", s, results);
    const auto rows = csv_rows(dir.path() / "sweep.csv",
                               "run,agents[*].params.config.delay,environments[0].params.config.theta,seed,status,"
                               "wall_s,min_pair_distance_m,close_encounters,steps_outside_limits,"
                               "mean_distance_to_poi_m,mean_path_length_m");
    ASSERT_EQ(rows.size(), 12U);
    EXPECT_EQ(rows[0],
              (std::vector<std::string>{"c0-s4", "50", "1.0", "4", "ok", "0.500", "0.25", "3", "0", "1", "3"}));
    EXPECT_EQ(rows[1][4], "failed");
    EXPECT_EQ(rows[1][6], "") << "a failed run has no figures";
    record::write_sweep_plot(dir.path() / "sweep.png", s, results);
    EXPECT_GT(std::filesystem::file_size(dir.path() / "sweep.png"), 10000U);
}

TEST(sweep, mistakes_are_config_errors_with_their_path) {
    const temp_dir dir;
    dir.write_json("experiment.json", experiment());
    const auto error = [&](const std::string& text) {
        try {
            static_cast<void>(record::read_sweep(dir.write_json("bad.json", json::parse(text))));
        } catch (const config_error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(error(R"({"experiment": "experiment.json", "parameters": {"agents[5].params.config.delay": [1]}})")
                  .find("element [5]"),
              std::string::npos);
    EXPECT_NE(error(R"({"experiment": "missing.json", "parameters": {"a": [1]}})").find("cannot read"),
              std::string::npos);
    EXPECT_NE(error(R"({"experiment": "experiment.json"})").find("either parameters"), std::string::npos);
    EXPECT_NE(error(R"({"experiment": "experiment.json", "parameters": {"agents[0].params.config.delay": []}})")
                  .find("at least one value"),
              std::string::npos);
    EXPECT_NE(error(R"({"experiment": "experiment.json", "parameters": {"agents[0].params.config.delay": [1]},
                        "seed": [1]})")
                  .find("did you mean \"seeds\""),
              std::string::npos);
    EXPECT_NE(error(R"({"experiment": "experiment.json", "combinations": [{"agents[0].params.config.delay": 1},
                        {"agents[1].params.config.delay": 2}]})")
                  .find("combinations[1]"),
              std::string::npos);
}

TEST(sweep, a_grid_past_the_cap_is_refused_before_it_is_built) {
    const temp_dir dir;
    dir.write_json("experiment.json", experiment());
    json grid = json::object();
    for (int p = 0; p < 6; ++p) {  // 10^12 runs: built first, the grid took gigabytes and then bad_alloc
        grid[fmt::format("agents[0].params.config.p{}", p)] = {{"from", 1}, {"to", 100}, {"step", 1}};
    }
    const auto file = dir.write_json("huge.json", {{"experiment", "experiment.json"}, {"parameters", grid}});
    try {
        static_cast<void>(record::read_sweep(file));
        ADD_FAILURE() << "a grid of 10^12 runs was accepted";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("at most 100,000"), std::string::npos) << e.what();
    }
}

TEST(sweep, a_sweep_file_that_never_ends_is_refused_at_64_mib) {
    try {
        static_cast<void>(record::read_sweep("/dev/zero"));
        ADD_FAILURE() << "/dev/zero was read as a sweep";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("larger than 64 MiB"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace maf::test
