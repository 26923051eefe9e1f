// The maf command as a user runs it: help, version, plugins, validate and its exit statuses.

#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "support.hpp"

namespace maf::test {
namespace {

json hello_config() {
    return json::parse(read_file(source_dir() / "experiments" / "hello_world.json"));
}

TEST(cli, version_and_help) {
    const auto v = run_maf({"--version"});
    EXPECT_EQ(v.exit_code, 0);
    EXPECT_NE(v.out.find("maf 0."), std::string::npos) << v.out;
    for (const auto* sub : {"run", "validate", "plugins", "host"}) {
        const auto h = run_maf({sub, "--help"});
        EXPECT_EQ(h.exit_code, 0) << sub;
        EXPECT_NE(h.out.find("Usage"), std::string::npos) << sub << h.out;
    }
    const auto run_help = run_maf({"run", "--help"});
    for (const auto* option : {"--clock", "--duration", "--seed", "--out", "--log-level"}) {
        EXPECT_NE(run_help.out.find(option), std::string::npos) << option;
    }
    EXPECT_NE(run_help.out.find("Ctrl-\\ (SIGQUIT) is the emergency stop"), std::string::npos) << run_help.out;
    const auto top = run_maf({"--help"});
    EXPECT_NE(top.out.find("validate"), std::string::npos);
    EXPECT_EQ(top.out.find("worker"), std::string::npos) << "the internal worker command is hidden";
}

TEST(cli, a_usage_error_exits_2) {
    EXPECT_EQ(run_maf({"run"}).exit_code, 2);
    EXPECT_EQ(run_maf({"frobnicate"}).exit_code, 2);
    EXPECT_EQ(run_maf({"run", "experiments/hello_world.json", "--clock", "sundial"}, source_dir()).exit_code, 2);
}

TEST(cli, a_host_without_a_job_key_of_its_own_starts_nothing) {
    const temp_dir dir;
    const auto no_key = run_maf({"host", "--redis", "127.0.0.1:1", "--job-key-env", "MAF_TEST_UNSET_KEY", "--dir",
                                 (dir.path() / "h").string()});
    EXPECT_EQ(no_key.exit_code, 2) << no_key.err;
    EXPECT_NE(no_key.err.find("--job-key-env: hosts run only jobs signed with a job key, and environment variable "
                              "MAF_TEST_UNSET_KEY holds none: make one with `openssl rand -hex 32`"),
              std::string::npos)
        << no_key.err;
    const auto file = dir.path() / "key";
    std::ofstream(file) << "0123456789abcdef0123456789abcdef\n";
    std::filesystem::permissions(file, std::filesystem::perms::owner_read | std::filesystem::perms::others_read);
    const auto shared = run_maf(
        {"host", "--redis", "127.0.0.1:1", "--job-key-file", file.string(), "--dir", (dir.path() / "h").string()});
    EXPECT_EQ(shared.exit_code, 2) << shared.err;
    EXPECT_NE(shared.err.find("can be read by other users: `chmod 600"), std::string::npos) << shared.err;
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "h")) << "a host without a key made its directory";
}

TEST(cli, the_readers_of_a_run_without_positions_say_which_logger_records_them) {
    const temp_dir dir;
    const auto run = dir.path() / "run";
    const auto r = run_maf({"run", (source_dir() / "experiments" / "hello_world.json").string(), "--clock", "virtual",
                            "--duration", "1", "--out", run.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* command : {"metrics", "plot", "view"}) {
        const auto read = run_maf({command, run.string()}, {}, std::chrono::seconds(20));
        EXPECT_EQ(read.exit_code, 1) << command << ": " << read.err;
        EXPECT_NE(read.err.find("has no positions.csv: the run recorded no positions. Add {\"class_name\": "
                                "\"PositionLogger\"} to the experiment's log_handlers"),
                  std::string::npos)
            << command << ": " << read.err;
    }
}

TEST(cli, out_must_be_a_new_or_empty_directory) {
    const temp_dir dir;
    const auto config = dir.write_json("hello.json", hello_config());
    const auto run_into = [&](const std::string& out) {
        return run_maf({"run", config.string(), "--clock", "virtual", "--duration", "0.5", "--out", out});
    };
    const auto refused = [&](const std::string& out, const std::string& why) {
        const auto r = run_into(out);
        EXPECT_EQ(r.exit_code, 2) << out << ": " << r.err;
        EXPECT_NE(r.err.find("run.out"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find(why), std::string::npos) << r.err;
    };
    refused("", "must name a directory");
    refused("/", "is not empty");
    const auto foreign = dir.path() / "foreign";
    std::filesystem::create_directories(foreign);
    std::ofstream(foreign / "thesis.tex") << "mine\n";
    refused(foreign.string(), "is not empty");
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(foreign), {}), 1) << "nothing written into it";
    refused((foreign / "thesis.tex").string(), "is a file");
    refused((foreign / "thesis.tex" / "run").string(), "is not a directory this user may write in");

    const auto empty = dir.path() / "empty";
    std::filesystem::create_directories(empty);
    const auto ok = run_into(empty.string());
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_TRUE(std::filesystem::exists(empty / "summary.json"));
    refused(empty.string(), "already holds a run");
    const auto nested = run_into((dir.path() / "a" / "b" / "c").string());
    EXPECT_EQ(nested.exit_code, 0) << nested.err;
}

TEST(cli, plugins_lists_builtins_and_plugin_classes_with_descriptions) {
    const auto r = run_maf({"plugins"});
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find("HelloWorldAgent"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("RedisCommunicator"), std::string::npos);
    EXPECT_NE(r.out.find("agents:"), std::string::npos);
    const auto p = run_maf({"plugins", "--plugin", example_plugin().string()});
    EXPECT_EQ(p.exit_code, 0) << p.err;
    EXPECT_NE(p.out.find("CounterAgent"), std::string::npos) << p.out;
    EXPECT_NE(p.out.find(example_plugin().string()), std::string::npos);
    const auto bad = run_maf({"plugins", "--plugin", "/nonexistent.so"});
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("/nonexistent.so does not exist"), std::string::npos);
}

TEST(cli, plugins_details_lists_a_classes_keys_from_its_declaration) {
    const auto drone = run_maf({"plugins", "--details", "VirtualDrone2D"});
    EXPECT_EQ(drone.exit_code, 0) << drone.err;
    for (const char* line : {"VirtualDrone2D (agent)", "  delay  a number, default 100",
                             "  max_vel  a number, default 0.35", "  agent_id  a string, required",
                             "  initial_position.uniform.min_separation  a number, "
                             "default 0.3",
                             "  vicinity_limit.x  a number, default 0.5"}) {
        EXPECT_NE(drone.out.find(line), std::string::npos) << line << "\n" << drone.out;
    }
    EXPECT_EQ(drone.out.find("CFDrone2D"), std::string::npos);
    // The example plugin's required `home`, which only its source told before.
    const auto plugin = run_maf({"plugins", "--plugin", example_plugin().string(), "--details", "HomingController"});
    EXPECT_EQ(plugin.exit_code, 0) << plugin.err;
    EXPECT_NE(plugin.out.find("  home.x  a number, required"), std::string::npos) << plugin.out;
    EXPECT_NE(plugin.out.find(example_plugin().string()), std::string::npos) << plugin.out;
    const auto every = run_maf({"plugins", "--details"});
    EXPECT_EQ(every.exit_code, 0) << every.err;
    for (const char* name : {"RedisCommunicator (communicator)", "WebViewer (log handler)", "GoToPointController"}) {
        EXPECT_NE(every.out.find(name), std::string::npos) << name;
    }
    const auto typo = run_maf({"plugins", "--details", "VirtualDrone"});
    EXPECT_EQ(typo.exit_code, 2);
    EXPECT_NE(typo.err.find("did you mean \"VirtualDrone2D\""), std::string::npos) << typo.err;
}

TEST(cli, configuration_md_names_every_key_the_built_in_classes_declare) {
    // docs/configuration.md's table of built-in classes and the classes' declarations must not drift apart.
    std::ifstream page(source_dir() / "docs" / "configuration.md");
    std::map<std::string, std::string> rows;
    for (std::string line; std::getline(page, line);) {
        if (line.starts_with("| `") && line.find("` | ") != std::string::npos) {
            rows[line.substr(3, line.find('`', 3) - 3)] = line;
        }
    }
    // Each class as `maf plugins --details` prints it: "Name (kind): ...", then "  key  type, default" lines.
    const auto every = run_maf({"plugins", "--details"});
    ASSERT_EQ(every.exit_code, 0) << every.err;
    std::map<std::string, std::set<std::string>> declared;
    std::string current;
    std::istringstream lines(every.out);
    for (std::string line; std::getline(lines, line);) {
        if (!line.empty() && line[0] != ' ') {
            current = line.substr(0, line.find(' '));
        } else if (line.starts_with("  ") && !line.starts_with("   ") && line.find("  ", 2) != std::string::npos) {
            const std::string key = line.substr(2, line.find("  ", 2) - 2);
            declared[current].insert(key.substr(0, key.find('.')));
        }
    }
    int checked = 0;
    for (const auto& [name, keys] : declared) {
        ASSERT_TRUE(rows.contains(name)) << name << " has no row in docs/configuration.md";
        for (const auto& top : keys) {
            const bool perception = top == "vicinity_limit" || top == "field_size" || top == "clip_size_factor" ||
                                    top == "sigma" || top.ends_with("_amplitude") || top == "wall_value";
            if (!perception) {  // the rows point to docs/perception.md for those
                EXPECT_NE(rows[name].find("`" + top + "`"), std::string::npos)
                    << name << "'s row in docs/configuration.md does not name `" << top << "`";
            }
        }
        ++checked;
    }
    EXPECT_GE(checked, 15) << every.out;
}

TEST(cli, validate_accepts_the_shipped_and_the_reference_experiments) {
    int shipped = 0;
    for (const auto& e : std::filesystem::directory_iterator(source_dir() / "experiments")) {
        if (!e.is_regular_file()) {
            continue;  // models/ and training/ hold what some experiments use, not experiments
        }
        // From the repository's root, as the README runs them: DQNController's model paths start there. The
        // example plugin is where this build made it, not where the release build does.
        auto file = e.path();
        const temp_dir dir;
        if (json doc = json::parse(read_file(file)); doc.contains("plugins")) {
            doc["plugins"] = json::array({example_plugin().string()});
            doc["run"]["folder"] = (source_dir() / "experiments").string();
            file = dir.write_json(e.path().filename().string(), doc);
        }
        const auto r = run_maf({"validate", file.string()}, source_dir());
        EXPECT_EQ(r.exit_code, 0) << e.path() << ": " << r.err;
        ++shipped;
    }
    EXPECT_GE(shipped, 2);
    const auto ref = run_maf({"validate", (test_data() / "reference-configs" / "hello_world.json").string()});
    EXPECT_EQ(ref.exit_code, 0) << ref.err;
}

struct bad_config {
    std::string name;
    std::function<void(json&)> mutate;
    std::vector<std::string> expected;  ///< substrings of the error message
};

void PrintTo(const bad_config& c, std::ostream* os) {
    *os << c.name;
}

class validate_errors : public ::testing::TestWithParam<bad_config> {};

TEST_P(validate_errors, exit_2_with_the_json_path_and_nothing_started) {
    temp_dir dir;
    json config = hello_config();
    GetParam().mutate(config);
    const auto file = dir.write_json("experiment.json", config);
    for (const auto* command : {"validate", "run"}) {
        const auto r = run_maf({command, file.string()}, dir.path());
        EXPECT_EQ(r.exit_code, 2) << command << ": " << r.err;
        for (const auto& s : GetParam().expected) {
            EXPECT_NE(r.err.find(s), std::string::npos) << command << ": expected \"" << s << "\" in: " << r.err;
        }
        EXPECT_EQ(r.out, "");
    }
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "runs")) << "a run directory was made for a bad config";
}

INSTANTIATE_TEST_SUITE_P(
    kinds, validate_errors,
    ::testing::Values(
        bad_config{"unknown_class",
                   [](json& c) { c["agents"][0]["class_name"] = "HelloAgent"; },
                   {"agents[0].class_name", "unknown agent class \"HelloAgent\"",
                    "Known agent classes: CFDrone2D, CFDrone3D, HelloWorldAgent, VirtualDrone2D, VirtualDrone3D"}},
        bad_config{
            "a_3d_world_point_without_z",
            [](json& c) {
                c["environments"][0] = {
                    {"class_name", "FieldModulationEnvironment"},
                    {"params",
                     {{"config",
                       {{"space_limit", {{"x_min", -1}, {"x_max", 1}, {"y_min", -1}, {"y_max", 1}, {"z_max", 2}}},
                        {"modulations", json::array({{{"x", 0}, {"y", 0}, {"z", 1}}, {{"x", 0.5}, {"y", 0}}})}}}}}};
            },
            {"environments[0].params.config.modulations[1].z: required key is missing"}},
        bad_config{"misspelt_key",
                   [](json& c) { c["agents"][0]["params"]["config"]["dealy"] = 5; },
                   {"agents[0].params.config.dealy", "did you mean \"delay\"?"}},
        bad_config{"missing_required_key",
                   [](json& c) { c["agents"][0]["params"]["config"].erase("agent_id"); },
                   {"agents[0].params.config.agent_id: required key is missing"}},
        bad_config{"wrong_type",
                   [](json& c) { c["environments"][0]["params"]["config"]["delay"] = "1s"; },
                   {"environments[0].params.config.delay: expected a number, found string \"1s\""}},
        bad_config{"out_of_range",
                   [](json& c) { c["agents"][0]["params"]["config"]["delay"] = -10; },
                   {"agents[0].params.config.delay: must be greater than 0, found -10"}},
        bad_config{"process_on_memory",
                   [](json& c) { c["agents"][0]["worker"] = "Process"; },
                   {"agents[0].worker", "RedisCommunicator"}},
        bad_config{"virtual_without_duration", [](json& c) { c["run"]["clock"] = "virtual"; }, {"run.duration"}}),
    [](const auto& p) { return p.param.name; });

TEST(cli, invalid_json_reports_line_and_column_with_exit_2) {
    temp_dir dir;
    const auto file = dir.path() / "broken.json";
    std::ofstream(file) << "{\n  \"agents\": [\n    {\"class_name\" \"HelloWorldAgent\"}\n  ]\n}\n";
    const auto r = run_maf({"validate", file.string()});
    EXPECT_EQ(r.exit_code, 2);
    // The position is where the parser stopped: the end of the string that should have been a ':'.
    EXPECT_NE(r.err.find("broken.json: invalid JSON at line 3, column 35"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("expected ':'"), std::string::npos) << r.err;
}

TEST(cli, hostile_files_are_config_errors_not_crashes_or_hangs) {
    temp_dir dir;
    const auto expect_refused = [](const std::filesystem::path& file, const std::string& why) {
        const auto r = run_maf({"validate", file.string()}, {}, std::chrono::seconds(30));
        EXPECT_EQ(r.exit_code, 2) << file << ": " << r.err;
        EXPECT_NE(r.err.find(why), std::string::npos) << r.err;
    };
    const auto deep = dir.path() / "deep.json";
    std::ofstream(deep) << std::string(100000, '[') << std::string(100000, ']');  // crashed the parser
    expect_refused(deep, "nested deeper than 64 levels");
    expect_refused("/dev/zero", "larger than 64 MiB");  // was read forever
    json config = hello_config();
    config["run"]["seed"] = 12345;
    const auto huge = dir.path() / "huge.json";
    std::string text = config.dump();
    text.replace(text.find("12345"), 5, "1e309");
    std::ofstream(huge) << text;
    expect_refused(huge, "number overflow");  // was a raw parser error, exit 1
    config = hello_config();
    config["agents"][0]["count"] = 1000000;  // took all the machine's memory, then the OOM killer took it
    config["agents"][0]["params"]["config"]["agent_id"] = "a{i}";
    expect_refused(dir.write_json("million.json", config), "must be from 1 to 200000");
    config["agents"][0]["count"] = 1e8;  // validate alone took 9 GB
    expect_refused(dir.write_json("hundred_million.json", config), "must be from 1 to 200000");
    // 10,000 drones with fields of 4001 x 4001 need 640 GB: refused by the estimate, before anything is built.
    json swarm = json::parse(read_file(source_dir() / "experiments" / "swarm_10k.json"));
    const auto ok = run_maf({"validate", dir.write_json("swarm.json", swarm).string()});
    EXPECT_EQ(ok.exit_code, 0) << ok.err;
    EXPECT_NE(ok.out.find("a run needs about"), std::string::npos) << ok.out;
    swarm["agents"][0]["params"]["config"]["field_size"] = 4001;
    expect_refused(dir.write_json("fields.json", swarm), "the largest share: 10000 VirtualDrone2D at 61 MiB each");
    const auto run = run_maf({"run", (dir.path() / "fields.json").string(), "--out", (dir.path() / "r").string()});
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "r")) << "nothing was started";
    const auto threads = run_maf({"run", (source_dir() / "experiments" / "hello_world.json").string(), "--threads",
                                  "100000", "--clock", "virtual", "--duration", "1"});
    EXPECT_EQ(threads.exit_code, 2) << threads.err;  // started 32,000 threads
    EXPECT_NE(threads.err.find("run.threads: must be at most 1024"), std::string::npos) << threads.err;
    const auto ports = run_maf({"crazyflie-sim", "--port", "65535", "--count", "2"});
    EXPECT_EQ(ports.exit_code, 2);  // announced port 65536 and bound a random one
    EXPECT_NE(ports.err.find("end past port 65535"), std::string::npos) << ports.err;
}

TEST(cli, an_experiment_loads_a_plugin_and_runs_its_classes) {
    temp_dir dir;
    const json config = {
        {"run", {{"clock", "virtual"}, {"duration", 5}}},
        {"plugins", json::array({example_plugin().string()})},
        {"agents", json::array({{{"class_name", "CounterAgent"},
                                 {"params",
                                  {{"config", {{"agent_id", "c"}, {"start", 10}}},
                                   {"controller",
                                    {{"class_name", "CounterController"},
                                     {"params", {{"config", {{"increment", 2}, {"limit", 16}}}}}}}}}}})}};
    const auto file = dir.write_json("plugin.json", config);
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "run").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(read_file(dir.path() / "run" / "counter_c.csv"),
              "time_s,value\n0.000,12\n1.000,14\n2.000,16\n3.000,16\n4.000,16\n");
}

TEST(cli, an_experiment_with_a_missing_plugin_is_a_config_error) {
    temp_dir dir;
    json config = hello_config();
    config["plugins"] = json::array({"libnothere.so"});
    const auto file = dir.write_json("x.json", config);
    const auto r = run_maf({"validate", file.string()});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("plugins[0]"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("libnothere.so does not exist"), std::string::npos) << r.err;
}

TEST(cli, field_reproduces_the_golden_cases_with_both_paths) {
    const auto golden = json::parse(read_file(test_data() / "golden" / "fields.json"));
    for (const std::vector<std::string>& extra :
         {std::vector<std::string>{}, std::vector<std::string>{"--reference"}}) {
        std::vector<std::string> args{"field", (test_data() / "golden" / "fields.json").string()};
        args.insert(args.end(), extra.begin(), extra.end());
        const auto r = run_maf(args);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto results = json::parse(r.out)["results"];
        ASSERT_EQ(results.size(), golden["cases"].size());
        for (std::size_t i = 0; i < results.size(); ++i) {
            EXPECT_EQ(results[i]["action"], golden["cases"][i]["action"]) << i;
            double worst = 0;
            for (std::size_t row = 0; row < 84; ++row) {
                for (std::size_t q = 0; q < 84; ++q) {
                    worst = std::max(worst, std::abs(results[i]["field"][row][q].get<double>() -
                                                     golden["cases"][i]["field"][row][q].get<double>()));
                }
            }
            EXPECT_LE(worst, 1e-5) << i;
        }
    }
}

TEST(cli, the_shipped_scenario_runs_as_the_readme_shows) {
    const temp_dir dir;
    const auto png = dir.path() / "field.png";
    const auto r = run_maf({"field", (source_dir() / "experiments" / "scenarios" / "two_neighbours.json").string(),
                            "--png", png.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // Two neighbours on its left (+y) push it right, and the point of interest at -y pulls it right too.
    EXPECT_EQ(json::parse(r.out)["action"], "RIGHT") << r.out;
    EXPECT_GT(std::filesystem::file_size(png), 1000U);
}

TEST(cli, field_reads_one_scenario_and_reports_its_errors_by_path) {
    temp_dir dir;
    const auto ok = dir.write_json("one.json", {{"center", {0, 0}}, {"points_of_interest", {{0.3, 0}}}});
    const auto r = run_maf({"field", ok.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto out = json::parse(r.out);
    EXPECT_EQ(out["action"], "FRONT");  // the only point of interest lies ahead (+x)
    EXPECT_EQ(out["field"].size(), 84U);
    EXPECT_EQ(out["pooled_sum"].size(), 3U);
    const auto bad = dir.write_json("bad.json", {{"center", {0, 0}}, {"neighbours", {{1, "a"}}}});
    const auto e = run_maf({"field", bad.string()});
    EXPECT_EQ(e.exit_code, 2);
    EXPECT_NE(e.err.find("neighbours[0]"), std::string::npos) << e.err;
}

TEST(cli, field_png_writes_a_heatmap_per_case) {
    temp_dir dir;
    const auto one = dir.write_json("one.json", {{"center", {0, 0}}, {"points_of_interest", {{0.3, 0.2}}}});
    const auto r = run_maf({"field", one.string(), "--png", (dir.path() / "f.png").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string png = read_file(dir.path() / "f.png");
    ASSERT_GT(png.size(), 1000U);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    auto be32 = [&](std::size_t at) {
        return (static_cast<unsigned char>(png[at]) << 24U) | (static_cast<unsigned char>(png[at + 1]) << 16U) |
               (static_cast<unsigned char>(png[at + 2]) << 8U) | static_cast<unsigned char>(png[at + 3]);
    };
    EXPECT_EQ(be32(16), 84U * 6 + 80);  // IHDR width: 6 px a cell and the margins
    const auto many = run_maf(
        {"field", (test_data() / "golden" / "fields.json").string(), "--png", (dir.path() / "case.png").string()});
    ASSERT_EQ(many.exit_code, 0) << many.err;
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "case-0.png"));
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "case-23.png"));
}

TEST(cli, bench_swarm_compares_the_blocks_with_the_reference_path_run_by_run) {
    const auto r =
        run_maf({"bench", "swarm", "--agents", "600", "--ticks", "3", "--decision-only", "--compare", "--repeat", "3"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto out = json::parse(r.out);
    for (const auto* path : {"components", "blocks"}) {
        const auto& runs = out[path]["ticks_per_s_runs"];
        ASSERT_EQ(runs.size(), 3U) << path;
        EXPECT_TRUE(std::is_sorted(runs.begin(), runs.end())) << path;
        EXPECT_EQ(out[path]["ticks_per_s"], runs[1]) << path << ": the median";
    }
    EXPECT_DOUBLE_EQ(out["blocks_over_components"].get<double>(),
                     out["blocks"]["ticks_per_s"].get<double>() / out["components"]["ticks_per_s"].get<double>());
    const auto alone = run_maf({"bench", "swarm", "--agents", "300", "--ticks", "3", "--no-blocks"});
    ASSERT_EQ(alone.exit_code, 0) << alone.err;
    EXPECT_EQ(json::parse(alone.out)["blocks"], false);
}

TEST(cli, bench_perception_prints_the_medians_as_json) {
    const auto r = run_maf({"bench", "perception", "--repetitions", "3"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto out = json::parse(r.out);
    EXPECT_GT(out["full_step_us"].get<double>(), 0);
    EXPECT_GT(out["decision_step_us"].get<double>(), 0);
    EXPECT_GT(out["reference_step_us"].get<double>(), 0);
}

TEST(cli, bench_swarm_prints_its_figures_as_json) {
    for (const auto* mode : {"", "--decision-only"}) {
        std::vector<std::string> args{"bench", "swarm", "--agents", "300", "--ticks", "5"};
        if (*mode != 0) {
            args.emplace_back(mode);
        }
        const auto r = run_maf(args);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto out = json::parse(r.out);
        EXPECT_EQ(out["agents"], 300);
        EXPECT_EQ(out["ticks"], 5);
        EXPECT_EQ(out["decision_only"], *mode != 0);
        for (const auto* key : {"wall_s", "ticks_per_s", "agent_steps_per_s"}) {
            EXPECT_GT(out[key].get<double>(), 0) << key;
        }
    }
}

TEST(cli, a_swarm_bench_larger_than_an_experiment_may_be_is_refused_before_it_is_built) {
    for (const auto* command : {"swarm", "distributed"}) {
        // a billion drones: the points of interest alone were built for minutes before the run was refused
        const auto r = run_maf({"bench", command, "--agents", "1000000000"}, {}, std::chrono::seconds(20));
        EXPECT_EQ(r.exit_code, 2) << command << ": " << r.err;
        EXPECT_NE(r.err.find("--agents"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("200000"), std::string::npos) << r.err;
    }
}

TEST(cli, validate_says_what_worker_processes_publish_and_warns_when_fields_cross_them) {
    const temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_20.json"));
    config["agents"][0]["count"] = 200;
    config["agents"][0]["params"]["config"]["initial_position"]["uniform"] = {
        {"x_min", -5}, {"x_max", 5}, {"y_min", -5}, {"y_max", 5}};  // room for 200 drones 0.3 m apart
    config["agents"][0]["worker"] = "Process";
    config["agents"][0]["processes"] = 4;
    config["communicators"] = json::array({{{"class_name", "RedisCommunicator"}}});
    // Fields published (the default): 200 x 84 x 84 floats ten times a second, about 54 MiB/s.
    const auto fields = run_maf({"validate", dir.write_json("fields.json", config).string()});
    EXPECT_EQ(fields.exit_code, 0) << fields.err;
    EXPECT_NE(fields.out.find("publish about 54 MiB/s"), std::string::npos) << fields.out;
    EXPECT_NE(fields.err.find("Give drones publish_field false"), std::string::npos) << fields.err;
    config["agents"][0]["params"]["config"]["publish_field"] = false;
    const auto light = run_maf({"validate", dir.write_json("light.json", config).string()});
    EXPECT_EQ(light.exit_code, 0) << light.err;
    EXPECT_NE(light.out.find("KiB/s"), std::string::npos) << light.out;
    EXPECT_EQ(light.err.find("warning"), std::string::npos) << light.err;
}

}  // namespace
}  // namespace maf::test
