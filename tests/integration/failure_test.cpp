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
    EXPECT_EQ(WEXITSTATUS(status), 1) << "what it had not written is lost: " << p.err();
    EXPECT_NE(p.err().find("log_handlers[0] (SlowLogger) (process " + std::to_string(children[0]) +
                           ") did not stop within 1 s; killing it"),
              std::string::npos)
        << p.err();
    EXPECT_FALSE(process_exists(children[0]));
    const auto summary = json::parse(read_file(dir.path() / "r" / "summary.json"));
    EXPECT_TRUE(summary["failed"].get<bool>());
    EXPECT_NE(summary["reason"].get<std::string>().find("did not stop within 1 s (run.grace_s)"), std::string::npos);
}

/// hello_world with an agent whose third step never returns, and a grace period of 1 s.
json with_a_stuck_step(const std::string& worker, const std::string& clock) {
    json config = with_plugin(hello());
    config["run"] = {{"grace_s", 1}, {"clock", clock}, {"duration", 600}};
    config["agents"].push_back(agent("StuckAgent", {{"agent_id", "s"}, {"delay", 100}, {"stuck_at", 3}}, worker));
    return config;
}

/// Stops the run with `sig` once it has recorded a few rows; it must end within the grace period with status 1,
/// naming the stuck component, with a finished summary and the records of the others.
void expect_the_stuck_step_named(const temp_dir& dir, const json& config, int sig, const std::string& named) {
    const auto file = dir.write_json("stuck.json", config);
    const auto out = dir.path() / "r";
    child_process p({maf_binary().string(), "run", file.string(), "--out", out.string()});
    ASSERT_TRUE(eventually([&] { return line_count(out / "hello_world.csv") >= 3; }, 30s)) << p.err();
    std::this_thread::sleep_for(500ms);  // past the stuck step's start
    const auto stopped = std::chrono::steady_clock::now();
    p.signal(sig);
    const int status = p.wait(30s);
    ASSERT_TRUE(WIFEXITED(status)) << status << p.err();
    EXPECT_EQ(WEXITSTATUS(status), 1) << p.err();
    EXPECT_LT(std::chrono::steady_clock::now() - stopped, 10s) << "within the grace period of 1 s, and a margin";
    EXPECT_NE(p.err().find(named), std::string::npos) << p.err();
    const auto summary = json::parse(read_file(out / "summary.json"));
    EXPECT_TRUE(summary["finished"].get<bool>());
    EXPECT_TRUE(summary["failed"].get<bool>());
    EXPECT_GE(line_count(out / "hello_world.csv"), 3U);
}

TEST(failures, a_step_that_never_returns_ends_the_run_within_the_grace_period_of_a_sigint) {
    temp_dir dir;
    expect_the_stuck_step_named(dir, with_a_stuck_step("Thread", "realtime"), SIGINT,
                                "agents[1] (StuckAgent \"s\") failed: its step has not returned 1 s (run.grace_s) "
                                "after the stop (stop requested by Interrupt)");
}

TEST(failures, a_step_that_never_returns_under_the_virtual_clock_ends_the_run_on_sigterm) {
    temp_dir dir;
    json config = with_a_stuck_step("Thread", "virtual");
    config["agents"].back()["params"]["config"]["stuck_at"] = 200;  // the records of 20 s of simulated time first
    expect_the_stuck_step_named(dir, config, SIGTERM, "agents[1] (StuckAgent \"s\") failed: its step has not returned");
}

TEST(failures, a_stuck_step_in_a_worker_process_is_named_and_fails_the_run) {
    redis_server server;
    temp_dir dir;
    json config = with_a_stuck_step("Process", "realtime");
    config["communicators"] =
        json::array({{{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", server.port()}}}}}}});
    for (auto& section : {"environments", "agents", "log_handlers"}) {
        for (auto& c : config[section]) {
            c["params"].erase("communicator");
        }
    }
    expect_the_stuck_step_named(dir, config, SIGINT, "agents[1] (StuckAgent \"s\") failed: its step has not returned");
}

/// Stops one worker process of the reference Hello World with SIGSTOP: the run must fail within its
/// worker_timeout_s, naming that worker, instead of waiting for it for ever.
void expect_a_frozen_worker_named(const std::string& clock) {
    redis_server server;
    temp_dir dir;
    json config = json::parse(read_file(test_data() / "reference-configs" / "hello_world.json"));
    config["communicators"][0]["params"]["config"] = {{"port", server.port()}};
    config["run"] = {{"clock", clock}, {"duration", 100000}, {"worker_timeout_s", 2}, {"grace_s", 1}};
    const auto file = dir.write_json("hello.json", config);
    const auto out = dir.path() / "r";
    child_process p({maf_binary().string(), "run", file.string(), "--out", out.string()});
    const auto children = worker_processes(p.pid(), 3);
    ASSERT_EQ(children.size(), 3U);
    ASSERT_TRUE(eventually([&] { return line_count(out / "hello_world.csv") >= 3; }, 30s)) << p.err();
    std::this_thread::sleep_for(1500ms);  // every worker's heartbeat has been seen
    ASSERT_EQ(kill(children[1], SIGSTOP), 0);
    const auto frozen = std::chrono::steady_clock::now();
    const int status = p.wait(30s);
    ASSERT_TRUE(WIFEXITED(status)) << status << p.err();
    EXPECT_EQ(WEXITSTATUS(status), 1) << p.err();
    EXPECT_LT(std::chrono::steady_clock::now() - frozen, 10s) << "worker_timeout_s of 2 s, the grace and a margin";
    EXPECT_NE(p.err().find("its process has not been heard from for 2 s (run.worker_timeout_s)"), std::string::npos)
        << p.err();
    const auto summary = json::parse(read_file(out / "summary.json"));
    EXPECT_TRUE(summary["failed"].get<bool>());
    EXPECT_NE(summary["reason"].get<std::string>().find("has not been heard from"), std::string::npos);
    for (const pid_t c : children) {
        EXPECT_TRUE(eventually([&] { return !process_exists(c); }, 10s)) << "left behind: " << c;
    }
}

TEST(failures, a_frozen_worker_fails_a_virtual_clock_run_naming_it) {
    expect_a_frozen_worker_named("virtual");
}

TEST(failures, a_frozen_worker_fails_a_realtime_run_naming_it) {
    expect_a_frozen_worker_named("realtime");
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
