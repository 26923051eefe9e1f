// Scenarios of things going wrong during a run: a component that throws, one that will not stop,
// a component that ends the run, the root process killed.

#include <gtest/gtest.h>

#include <signal.h>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

json with_plugin(json config) {
    config["plugins"] = json::array({MAF_TEST_COMPONENTS});
    return config;
}

json hello() {
    return json::parse(read_file(source_dir() / "experiments" / "hello_world.json"));
}

json agent(const std::string& cls, json config, const std::string& worker = "Thread") {
    return {{"worker", worker}, {"class_name", cls}, {"params", {{"config", std::move(config)}}}};
}

TEST(failures, a_throwing_step_stops_the_run_with_status_1_naming_the_component) {
    temp_dir dir;
    json config = with_plugin(hello());
    config["agents"].push_back(agent("FailingAgent", {{"agent_id", "f"}, {"delay", 200}, {"fail_at", 3}}));
    const auto file = dir.write_json("fail.json", config);
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "r").string()});
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("agents[1] (FailingAgent \"f\") failed: sensor unplugged"), std::string::npos) << r.err;
    const auto summary = json::parse(read_file(dir.path() / "r" / "summary.json"));
    EXPECT_TRUE(summary["failed"].get<bool>());
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "r" / "hello_world.csv")) << "the logger was shut down normally";
}

TEST(failures, a_component_can_end_the_run_from_a_thread) {
    temp_dir dir;
    json config = with_plugin(hello());
    config["agents"].push_back(agent("StoppingAgent", {{"agent_id", "s"}, {"delay", 100}, {"stop_at", 3}}));
    const auto file = dir.write_json("stop.json", config);
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "r").string()}, {}, 20s);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("stopping: mission complete"), std::string::npos) << r.err;
}

TEST(failures, a_component_can_end_the_run_from_a_process) {
    redis_server server;
    temp_dir dir;
    json config = with_plugin(hello());
    config["communicators"] =
        json::array({{{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", server.port()}}}}}}});
    for (auto& section : {"environments", "agents", "log_handlers"}) {
        for (auto& c : config[section]) {
            c["params"].erase("communicator");
        }
    }
    config["agents"].push_back(agent("StoppingAgent", {{"agent_id", "s"}, {"delay", 100}, {"stop_at", 3}}, "Process"));
    const auto file = dir.write_json("stop.json", config);
    const auto r = run_maf({"run", file.string(), "--out", (dir.path() / "r").string()}, {}, 20s);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("stop requested through the communicator"), std::string::npos) << r.err;
    EXPECT_EQ(server.key_count(), 0);
}

TEST(failures, a_process_that_does_not_stop_is_killed_after_the_grace_period) {
    redis_server server;
    temp_dir dir;
    json config = with_plugin(json::object());
    config["run"] = {{"grace_s", 1}};
    config["communicators"] =
        json::array({{{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", server.port()}}}}}}});
    config["log_handlers"] = json::array({agent("SlowLogger", {{"shutdown_s", 120}}, "Process")});
    const auto file = dir.write_json("slow.json", config);
    child_process p({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "r").string()});
    const auto children = worker_processes(p.pid(), 1);
    ASSERT_EQ(children.size(), 1U);
    std::this_thread::sleep_for(300ms);
    p.signal(SIGTERM);
    const int status = p.wait(20s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << p.err();
    EXPECT_NE(p.err().find("log_handlers[0] (SlowLogger) (process " + std::to_string(children[0]) +
                           ") did not stop within 1 s; killing it"),
              std::string::npos)
        << p.err();
    EXPECT_FALSE(process_exists(children[0]));
}

TEST(failures, workers_stop_when_the_root_process_is_killed) {
    redis_server server;
    temp_dir dir;
    json config = json::parse(read_file(test_data() / "reference-configs" / "hello_world.json"));
    config["communicators"][0]["params"]["config"] = {{"port", server.port()}};
    const auto file = dir.write_json("hello.json", config);
    child_process p({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "r").string()});
    const auto children = worker_processes(p.pid(), 3);
    ASSERT_EQ(children.size(), 3U);
    p.signal(SIGKILL);
    static_cast<void>(p.wait(5s));
    for (const pid_t c : children) {
        EXPECT_TRUE(eventually([&] { return !process_exists(c); }, 10s)) << "orphan " << c;
    }
}

}  // namespace
}  // namespace maf::test
