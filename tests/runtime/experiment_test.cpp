#include "runtime/experiment.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <set>

#include "builtins.hpp"
#include "support.hpp"

namespace maf {
namespace {

json hello(json communicator = {{"class_name", "MemoryCommunicator"}}) {
    return {
        {"communicators", json::array({communicator})},
        {"environments",
         json::array({{{"class_name", "HelloWorldEnvironment"}, {"params", {{"config", {{"delay", 500}}}}}}})},
        {"agents", json::array({{{"class_name", "HelloWorldAgent"},
                                 {"params",
                                  {{"config", {{"agent_id", "A"}, {"delay", 250}}},
                                   {"controller", {{"class_name", "HelloWorldController"}}}}}}})},
        {"log_handlers", json::array({{{"class_name", "HelloWorldLogger"}}})},
    };
}

/// The config_error `load_experiment` raises for `doc`, or a test failure.
config_error error_of(const json& doc, const run_overrides& o = {}) {
    registry reg;
    register_builtins(reg);
    try {
        static_cast<void>(load_experiment(doc, "x.json", o, reg));
    } catch (const config_error& e) {
        return e;
    }
    ADD_FAILURE() << "no config_error for " << doc.dump();
    return config_error("", "");
}

experiment load(const json& doc, registry& reg, const run_overrides& o = {}) {
    register_builtins(reg);
    return load_experiment(doc, "experiments/hello.json", o, reg);
}

TEST(load_experiment, reads_components_periods_ids_and_defaults) {
    registry reg;
    const auto ex = load(hello(), reg);
    ASSERT_EQ(ex.components.size(), 3U);
    EXPECT_EQ(ex.components[0].path, "environments[0]");
    EXPECT_EQ(ex.components[0].period, std::chrono::milliseconds(500));
    EXPECT_EQ(ex.components[1].id, "A");
    EXPECT_EQ(ex.components[1].period, std::chrono::milliseconds(250));
    EXPECT_EQ(ex.components[1].controller_class, "HelloWorldController");
    EXPECT_EQ(ex.components[2].period, std::chrono::milliseconds(1000));  // the paper's default
    EXPECT_EQ(ex.run.name, "hello");
    EXPECT_EQ(ex.run.clock, clock_kind::realtime);
    ASSERT_EQ(ex.communicators.size(), 1U);  // one shared instance
    EXPECT_EQ(ex.components[2].name(), "log_handlers[0] (HelloWorldLogger)");
    EXPECT_EQ(ex.components[1].name(), "agents[0] (HelloWorldAgent \"A\")");
}

TEST(load_experiment, applies_command_line_overrides_to_the_resolved_config) {
    registry reg;
    run_overrides o;
    o.clock = "virtual";
    o.duration_s = 12;
    o.seed = 7;
    const auto ex = load(hello(), reg, o);
    EXPECT_EQ(ex.run.clock, clock_kind::virtual_time);
    EXPECT_EQ(ex.run.duration_s, 12);
    EXPECT_EQ(ex.run.seed, 7U);
    EXPECT_EQ(ex.document["run"]["clock"], "virtual");
    EXPECT_EQ(ex.document["run"]["seed"], 7);
    EXPECT_EQ(ex.document["run"]["name"], "hello");
}

TEST(load_experiment, component_communicator_settings_override_the_top_level_ones) {
    registry reg;
    json doc = hello({{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", 7000}, {"db", 1}}}}}});
    doc["agents"][0]["params"]["communicator"] = {{"class_name", "RedisCommunicator"},
                                                  {"params", {{"config", {{"db", 2}}}}}};
    const auto ex = load(doc, reg);
    ASSERT_EQ(ex.communicators.size(), 2U);
    EXPECT_EQ(ex.communicators[0].config, json({{"port", 7000}, {"db", 1}}));
    EXPECT_EQ(ex.communicators[1].config, json({{"port", 7000}, {"db", 2}}));
    EXPECT_EQ(ex.components[1].communicator, 1U);
    EXPECT_TRUE(ex.communicators[0].crosses_processes);
}

TEST(load_experiment, without_communicators_uses_memory) {
    registry reg;
    json doc = hello();
    doc.erase("communicators");
    const auto ex = load(doc, reg);
    ASSERT_EQ(ex.communicators.size(), 1U);
    EXPECT_EQ(ex.communicators[0].class_name, "MemoryCommunicator");
}

TEST(load_experiment_errors, names_that_are_paths_or_options_are_refused) {
    for (const std::string& bad :
         std::vector<std::string>{"..", ".hidden", "-rf", "a/b", "a b", "", std::string(101, 'x')}) {
        json doc = hello();
        doc["run"]["name"] = bad;
        const auto e = error_of(doc);
        EXPECT_EQ(e.path(), "run.name") << bad;
        EXPECT_NE(std::string(e.what()).find("letters, digits, '.', '_' or '-'"), std::string::npos) << e.what();
    }
    json doc = hello({{"class_name", "RedisCommunicator"}});
    doc["agents"][0]["worker"] = "Process";
    doc["agents"][0]["hosts"] = "../../x";
    EXPECT_EQ(error_of(doc).path(), "agents[0].hosts");
    // A file name that is not a plain name gives one.
    registry reg;
    register_builtins(reg);
    EXPECT_EQ(load_experiment(hello(), "my first/.my run (2).json", {}, reg).run.name, "_my_run__2_");
    EXPECT_TRUE(is_plain_name("swarm_20.v2-b"));
}

TEST(load_experiment_errors, shards_on_hosts_need_a_job_key_of_sixteen_bytes_or_more) {
    json doc = hello({{"class_name", "RedisCommunicator"}});
    doc["agents"][0]["worker"] = "Process";
    doc["agents"][0]["hosts"] = "lab-pc-2";
    doc["run"]["job_key_env"] = "MAF_TEST_NO_SUCH_KEY";
    unsetenv("MAF_TEST_NO_SUCH_KEY");
    auto e = error_of(doc);
    EXPECT_EQ(e.path(), "run.job_key_env");
    EXPECT_NE(std::string(e.what()).find("openssl rand -hex 32"), std::string::npos) << e.what();
    setenv("MAF_TEST_NO_SUCH_KEY", "short", 1);
    EXPECT_NE(std::string(error_of(doc).what()).find("the job key is 5 bytes; it must be at least 16"),
              std::string::npos);
    const test::temp_dir dir;
    const auto file = dir.path() / "job.key";
    std::ofstream(file) << "0123456789abcdef0123\n";
    doc["run"]["job_key_file"] = file.string();
    std::filesystem::permissions(file, std::filesystem::perms::owner_read | std::filesystem::perms::group_read);
    e = error_of(doc);
    EXPECT_EQ(e.path(), "run.job_key_file");
    EXPECT_NE(std::string(e.what()).find("can be read by other users: `chmod 600"), std::string::npos) << e.what();
    std::filesystem::permissions(file, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
    registry reg;
    register_builtins(reg);
    EXPECT_NO_THROW(static_cast<void>(load_experiment(doc, "x.json", {}, reg)));
    unsetenv("MAF_TEST_NO_SUCH_KEY");
}

TEST(load_experiment_errors, unknown_class_lists_the_known_ones) {
    json doc = hello();
    doc["agents"][0]["class_name"] = "HelloWorldAgnt";
    const auto e = error_of(doc);
    EXPECT_EQ(e.path(), "agents[0].class_name");
    const std::string what = e.what();
    EXPECT_NE(what.find("did you mean \"HelloWorldAgent\""), std::string::npos) << what;
    EXPECT_NE(what.find("Known agent classes: CFDrone2D, CFDrone3D, HelloWorldAgent, VirtualDrone2D, VirtualDrone3D"),
              std::string::npos)
        << what;
}

TEST(load_experiment_errors, class_of_the_wrong_kind_says_what_it_is) {
    json doc = hello();
    doc["agents"][0]["params"]["controller"]["class_name"] = "HelloWorldAgent";
    const auto e = error_of(doc);
    EXPECT_EQ(e.path(), "agents[0].params.controller.class_name");
    EXPECT_NE(std::string(e.what()).find("HelloWorldAgent is a agent, not a controller"), std::string::npos)
        << e.what();
}

TEST(load_experiment_errors, misspelt_key_gets_a_suggestion) {
    json doc = hello();
    doc["agents"][0]["params"]["config"]["dealy"] = 100;
    const auto e = error_of(doc);
    EXPECT_EQ(e.path(), "agents[0].params.config.dealy");
    EXPECT_NE(std::string(e.what()).find("did you mean \"delay\""), std::string::npos) << e.what();

    json top = hello();
    top["log_handler"] = json::array();
    EXPECT_NE(std::string(error_of(top).what()).find("did you mean \"log_handlers\""), std::string::npos);

    json entry = hello();
    entry["agents"][0]["wroker"] = "Thread";
    EXPECT_EQ(error_of(entry).path(), "agents[0].wroker");
}

TEST(load_experiment_errors, missing_required_key) {
    json doc = hello();
    doc["agents"][0]["params"]["config"].erase("agent_id");
    EXPECT_EQ(error_of(doc).path(), "agents[0].params.config.agent_id");
    json no_class = hello();
    no_class["environments"][0].erase("class_name");
    EXPECT_EQ(error_of(no_class).path(), "environments[0].class_name");
    json no_controller = hello();
    no_controller["agents"][0]["params"].erase("controller");
    EXPECT_EQ(error_of(no_controller).path(), "agents[0].params.controller");
}

TEST(load_experiment_errors, wrong_type) {
    json doc = hello();
    doc["agents"][0]["params"]["config"]["delay"] = "1000";
    const auto e = error_of(doc);
    EXPECT_EQ(e.path(), "agents[0].params.config.delay");
    EXPECT_NE(std::string(e.what()).find("expected a number, found string \"1000\""), std::string::npos);
    json agents = hello();
    agents["agents"] = json::object();
    EXPECT_EQ(error_of(agents).path(), "agents");
}

TEST(load_experiment_errors, value_out_of_range) {
    json doc = hello();
    doc["agents"][0]["params"]["config"]["delay"] = 0;
    EXPECT_EQ(error_of(doc).path(), "agents[0].params.config.delay");
    json port = hello({{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", 70000}}}}}});
    EXPECT_EQ(error_of(port).path(), "communicators[0].params.config.port");
    json worker = hello();
    worker["agents"][0]["worker"] = "Fiber";
    EXPECT_EQ(error_of(worker).path(), "agents[0].worker");
}

TEST(load_experiment_errors, process_worker_needs_a_communicator_across_processes) {
    json doc = hello();
    doc["agents"][0]["worker"] = "Process";
    const auto e = error_of(doc);
    EXPECT_EQ(e.path(), "agents[0].worker");
    EXPECT_NE(std::string(e.what()).find("RedisCommunicator"), std::string::npos);
}

TEST(load_experiment_errors, virtual_clock_needs_a_duration_and_process_workers_that_stay) {
    run_overrides o;
    o.clock = "virtual";
    EXPECT_EQ(error_of(hello(), o).path(), "run.duration");
    o.duration_s = 5;
    json doc = hello({{"class_name", "RedisCommunicator"}});
    doc["agents"][0]["worker"] = "Process";
    doc["agents"][0]["restart"] = "on-failure";
    EXPECT_EQ(error_of(doc, o).path(), "agents[0].restart");
    doc["agents"][0].erase("restart");
    registry reg;
    EXPECT_NO_THROW(static_cast<void>(load(doc, reg, o))) << "Process workers step in lock step through Redis";
    doc["log_handlers"][0]["worker"] = "Process";
    doc["log_handlers"][0]["params"]["communicator"] = {{"class_name", "RedisCommunicator"},
                                                        {"params", {{"config", {{"port", 6401}}}}}};
    EXPECT_EQ(error_of(doc, o).path(), "log_handlers[0].params.communicator")
        << "one barrier: every worker on one communicator";
}

TEST(load_experiment_errors, processes_spread_a_process_entry_over_shards) {
    json doc = hello({{"class_name", "RedisCommunicator"}});
    auto& agent = doc["agents"][0];
    agent["count"] = 10;
    agent["params"]["config"]["agent_id"] = "a{i}";
    agent["processes"] = 3;
    EXPECT_EQ(error_of(doc).path(), "agents[0].processes") << "only a Process entry has shards";
    agent["worker"] = "Process";
    agent["processes"] = 11;
    EXPECT_EQ(error_of(doc).path(), "agents[0].processes") << "no more shards than copies";
    agent["processes"] = 3;
    registry reg;
    const auto ex = load(doc, reg);
    ASSERT_EQ(ex.processes.size(), 3U);
    std::vector<std::size_t> sizes;
    for (const auto& p : ex.processes) {
        sizes.push_back(p.components.size());
    }
    EXPECT_EQ(sizes, (std::vector<std::size_t>{4, 3, 3}));
    EXPECT_EQ(ex.processes[1].name, "agents[0] shard 2 of 3");
    EXPECT_EQ(ex.processes[1].components.front()->id, "a4");
    EXPECT_NE(ex.processes[1].describe().find("3 components"), std::string::npos) << ex.processes[1].describe();
    agent.erase("processes");
    registry again;
    EXPECT_EQ(load(doc, again).processes.size(), 10U) << "without shards, a process per copy";
}

TEST(load_experiment_errors, duplicate_agent_id_and_stray_controller) {
    json doc = hello();
    doc["agents"].push_back(doc["agents"][0]);
    EXPECT_EQ(error_of(doc).path(), "agents[1].params.config.agent_id");
    json env = hello();
    env["environments"][0]["params"]["controller"] = {{"class_name", "HelloWorldController"}};
    EXPECT_EQ(error_of(env).path(), "environments[0].params.controller");
}

TEST(load_experiment_errors, agent_ids_are_checked_at_validate_time) {
    const auto with_ids = [](const std::vector<std::string>& ids) {
        json doc = hello();
        const json agent = doc["agents"][0];
        doc["agents"] = json::array();
        for (const auto& id : ids) {
            doc["agents"].push_back(agent);
            doc["agents"].back()["params"]["config"]["agent_id"] = id;
        }
        return doc;
    };
    // What users and the reference name drones: letters, digits, dashes, and Crazyflie URIs.
    registry reg;
    const auto ok =
        load(with_ids({"A", "drone-7", "cf_1.b", "radio://0/80/2M/E7E7E7E7E7", "udp://127.0.0.1:19850"}), reg);
    EXPECT_EQ(ok.components.size(), 7U);
    for (const std::string& bad :
         std::vector<std::string>{"", ".", "..", ".hidden", "two words", "new\nline", "comma,separated", "quote\"",
                                  std::string(101, 'a'), "caf\xc3\xa9"}) {
        const auto e = error_of(with_ids({bad}));
        EXPECT_EQ(e.path(), "agents[0].params.config.agent_id") << bad;
        EXPECT_NE(std::string(e.what()).find("not a valid id"), std::string::npos) << bad << ": " << e.what();
    }
    registry again;
    EXPECT_NO_THROW(static_cast<void>(load(with_ids({std::string(100, 'a')}), again))) << "100 characters are fine";
    const auto shared = error_of(with_ids({"a/b", "a_b"}));
    EXPECT_EQ(shared.path(), "agents[1].params.config.agent_id");
    EXPECT_NE(std::string(shared.what()).find("would share the record files fields/a_b"), std::string::npos)
        << shared.what();
}

TEST(load_experiment_errors, numbers_out_of_range_name_their_path) {
    const auto refused = [](const std::function<void(json&)>& edit, const std::string& path, const std::string& why) {
        json doc = hello();
        edit(doc);
        const auto e = error_of(doc);
        EXPECT_EQ(e.path(), path) << doc.dump();
        EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    };
    const auto agent = [](json& d) -> json& { return d["agents"][0]["params"]["config"]; };
    refused([&](json& d) { agent(d)["delay"] = 1e-9; }, "agents[0].params.config.delay", "must be from 0.01 to");
    refused([&](json& d) { agent(d)["delay"] = 1e9; }, "agents[0].params.config.delay", "(a day)");
    refused([&](json& d) { agent(d)["delay"] = 1e15; }, "agents[0].params.config.delay", "out of range");
    refused([](json& d) { d["run"]["duration"] = 1e308; }, "run.duration", "out of range");
    refused([](json& d) { d["run"]["duration"] = 1e9; }, "run.duration", "at most 1e+08 seconds");
    // Seeds that wrapped to one value: each is refused rather than silently equal to the others.
    for (const double seed : {1e30, 3e19, 18446744073709551616.0}) {
        refused([&](json& d) { d["run"]["seed"] = seed; }, "run.seed", "expected an integer from 0 to");
    }
    refused([](json& d) { d["run"]["threads"] = 5e9; }, "run.threads", "out of range");
    refused([](json& d) { d["run"]["seed"] = -1; }, "run.seed", "expected a non-negative integer");
    registry reg;
    json fine = hello();
    fine["run"]["seed"] = 18446744073709551615ULL;
    agent(fine)["delay"] = 0.5;
    EXPECT_EQ(load(fine, reg).run.seed, 18446744073709551615ULL);
}

json swarm(json position_rule, unsigned count = 6) {
    return {
        {"run", {{"seed", 3}}},
        {"agents", json::array({{{"class_name", "VirtualDrone2D"},
                                 {"count", count},
                                 {"params",
                                  {{"config", {{"agent_id", "d-{i}"}, {"initial_position", std::move(position_rule)}}},
                                   {"controller", {{"class_name", "HillClimbingController"}}}}}}})}};
}

TEST(load_experiment, count_expands_ids_and_hands_each_copy_its_index) {
    registry reg;
    const json rule = {{"grid", {{"x_min", 0}, {"x_max", 3}, {"y_min", 0}, {"y_max", 2}}}};
    const auto ex = load(swarm(rule), reg);
    ASSERT_EQ(ex.components.size(), 6U);
    EXPECT_EQ(ex.components[0].id, "d-0");
    EXPECT_EQ(ex.components[5].id, "d-5");
    EXPECT_EQ(ex.components[4].path, "agents[0]#4");
    for (std::size_t k = 0; k < ex.components.size(); ++k) {
        const auto& c = ex.components[k];
        EXPECT_EQ(c.copy.index, k);
        EXPECT_EQ(c.copy.count, 6U);
        EXPECT_EQ(c.copy.entry, "agents[0]");
        EXPECT_EQ(c.config["initial_position"], rule) << "the drones apply their position rules themselves";
    }
    EXPECT_EQ(ex.document["agents"][0]["count"], 6) << "the saved config stays compact";
}

TEST(load_experiment, a_worker_process_builds_none_of_the_components_its_root_checked) {
    registry reg;
    register_builtins(reg);
    int built = 0;
    const auto& agent = std::get<component_factory>(reg.find(kind::agent, "HelloWorldAgent")->factory);
    reg.add(kind::agent, "CountedAgent", "HelloWorldAgent, counted", component_factory([&](component_args& a) {
                ++built;
                return agent(a);
            }));
    json doc = hello();
    doc["agents"][0]["class_name"] = "CountedAgent";
    doc["agents"][0]["count"] = 5;
    doc["agents"][0]["params"]["config"]["agent_id"] = "a{i}";
    const auto checked = load_experiment(doc, "x.json", {}, reg);
    EXPECT_EQ(built, 5);
    EXPECT_GT(checked.memory.bytes, 0U);
    const auto layout = load_experiment(doc, "x.json", {}, reg, component_checks::layout_only);
    EXPECT_EQ(built, 5) << "a worker process builds its own components only, when it runs them";
    ASSERT_EQ(layout.components.size(), checked.components.size());
    for (std::size_t i = 0; i < layout.components.size(); ++i) {
        EXPECT_EQ(layout.components[i].id, checked.components[i].id);
        EXPECT_EQ(layout.components[i].period, checked.components[i].period);
    }
    EXPECT_EQ(layout.components[layout.components.size() - 2].id, "a4");  // before the logger
    doc["agents"][0]["class_name"] = "NoSuchAgent";
    try {
        static_cast<void>(load_experiment(doc, "x.json", {}, reg, component_checks::layout_only));
        FAIL() << "an unknown class was accepted";
    } catch (const config_error& e) {
        EXPECT_EQ(e.path(), "agents[0].class_name");
    }
}

TEST(load_experiment_errors, count_needs_an_id_pattern) {
    json doc = swarm({{"x", 0}, {"y", 0}});
    doc["agents"][0]["params"]["config"]["agent_id"] = "drone";
    const auto e = error_of(doc);
    EXPECT_EQ(e.path(), "agents[0].params.config.agent_id");
    EXPECT_NE(std::string(e.what()).find("{i}"), std::string::npos);
    json bad_rule = swarm({{"grid", {{"x_min", 0}, {"x_max", -1}, {"y_min", 0}, {"y_max", 1}}}});
    EXPECT_EQ(error_of(bad_rule).path(), "agents[0].params.config.initial_position.grid.x_max");
}

TEST(read_json_file, reports_line_and_column_of_a_syntax_error) {
    test::temp_dir dir;
    const auto file = dir.path() / "bad.json";
    std::ofstream(file) << "{\n  \"agents\": [\n    {\"class_name\": \"X\",}\n  ]\n}\n";
    try {
        static_cast<void>(read_json_file(file));
        FAIL() << "no error";
    } catch (const config_error& e) {
        EXPECT_NE(std::string(e.what()).find("line 3, column 24"), std::string::npos) << e.what();
    }
    EXPECT_THROW(static_cast<void>(read_json_file(dir.path() / "missing.json")), config_error);
}

}  // namespace
}  // namespace maf
