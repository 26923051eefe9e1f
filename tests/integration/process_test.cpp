// Process workers on a real redis-server: the reference experiment unchanged, supervision, signals,
// a child killed, Redis killed mid-run.

#include <gtest/gtest.h>
#include <hiredis/hiredis.h>

#include <signal.h>
#include <regex>
#include <sstream>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

const std::filesystem::path reference = test_data() / "reference-configs" / "hello_world.json";

/// The reference Hello World, pointed at `port`, with options for the test.
std::filesystem::path reference_on(const temp_dir& dir, int port, json extra = json::object()) {
    json config = json::parse(read_file(reference));
    config["communicators"][0]["params"]["config"] = {{"port", port}};
    config["communicators"][0]["params"]["config"].update(extra);
    return dir.write_json("hello_redis.json", config);
}

/// The worker among `workers` that runs the component at `path`, or -1.
pid_t process_of(const std::vector<pid_t>& workers, const std::string& path) {
    for (const pid_t c : workers) {
        if (read_file("/proc/" + std::to_string(c) + "/cmdline").find(path) != std::string::npos) {
            return c;
        }
    }
    return -1;
}

void expect_gone(const std::vector<pid_t>& pids) {
    for (const pid_t pid : pids) {
        EXPECT_FALSE(process_exists(pid)) << "orphan process " << pid;
    }
}

TEST(process_workers, the_reference_hello_world_runs_unchanged_on_redis_at_6400) {
    redis_server server(6400);
    temp_dir dir;
    const auto r = run_maf({"run", reference.string(), "--duration", "3.5"}, dir.path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // In real time the processes' phases decide which counters meet; the shape is the paper's.
    const std::regex message(
        R"(\[\[HelloWorldController says hello (\d+)\] \| \[HelloWorldAgent says hello \1\]\] \| \[HelloWorldEnvironment says hello \d+\])");
    std::istringstream printed(r.out);
    int full = 0;
    for (std::string line; std::getline(printed, line);) {
        full += std::regex_match(line, message) ? 1 : 0;
    }
    EXPECT_GE(full, 2) << r.out;
    EXPECT_NE(r.err.find("started as process"), std::string::npos);
    EXPECT_EQ(server.key_count(), 0) << "the run's keys are removed at the end";
    const auto run = std::filesystem::directory_iterator(dir.path() / "runs" / "hello_world")->path();
    EXPECT_GE(line_count(run / "hello_world.csv"), 3U);
    const auto summary = json::parse(read_file(run / "summary.json"));
    EXPECT_EQ(summary["components"].size(), 3U) << "every child reported its statistics after shutdown";

    // The reference's swarm experiments too (one server on 6400 for all, so in this one test).
    for (const auto* name : {"circle_spin", "circle_around_center"}) {
        const auto out = dir.path() / name;
        const auto c = run_maf({"run", (test_data() / "reference-configs" / (std::string(name) + ".json")).string(),
                                "--duration", std::to_string(3 * time_scale()), "--out", out.string()});
        ASSERT_EQ(c.exit_code, 0) << name << ": " << c.err;
        EXPECT_GE(line_count(out / "positions.csv"), 1 + 5 * 20U) << name;
        EXPECT_GE(line_count(out / "fields" / "X.csv"), 1 + 20U) << name;
        EXPECT_EQ(server.key_count(), 0) << name;
    }
}

TEST(process_workers, sigint_stops_every_process_through_the_communicator) {
    redis_server server;
    temp_dir dir;
    const auto config = reference_on(dir, server.port());
    child_process p({maf_binary().string(), "run", config.string(), "--out", (dir.path() / "r").string()});
    const auto children = worker_processes(p.pid(), 3);
    ASSERT_EQ(children.size(), 3U) << p.err();
    ASSERT_TRUE(eventually([&] { return line_count(dir.path() / "r" / "hello_world.csv") >= 3; }));
    p.signal(SIGINT);
    const int status = p.wait(10s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << p.err();
    EXPECT_EQ(p.err().find("killing it"), std::string::npos) << "children stopped by themselves: " << p.err();
    expect_gone(children);
    const auto summary = json::parse(read_file(dir.path() / "r" / "summary.json"));
    EXPECT_EQ(summary["components"].size(), 3U) << summary.dump();
    EXPECT_EQ(server.key_count(), 0);
}

TEST(process_workers, a_child_killed_with_sigkill_stops_the_run_and_is_reported) {
    redis_server server;
    temp_dir dir;
    const auto config = reference_on(dir, server.port());
    child_process p({maf_binary().string(), "run", config.string(), "--out", (dir.path() / "r").string()});
    const auto children = worker_processes(p.pid(), 3);
    ASSERT_EQ(children.size(), 3U) << p.err();
    ASSERT_TRUE(eventually([&] { return line_count(dir.path() / "r" / "hello_world.csv") >= 2; }));
    const pid_t agent = process_of(children, "agents[0]");
    ASSERT_GT(agent, 0);
    ::kill(agent, SIGKILL);
    const int status = p.wait(15s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    const std::string err = p.err();
    EXPECT_NE(err.find("agents[0] (HelloWorldAgent \"A\") failed: its process " + std::to_string(agent) +
                       " was killed by signal 9"),
              std::string::npos)
        << err;
    expect_gone(children);
    EXPECT_GE(line_count(dir.path() / "r" / "hello_world.csv"), 2U);
}

TEST(process_workers, restart_on_failure_brings_a_dead_child_back) {
    redis_server server;
    temp_dir dir;
    json config = json::parse(read_file(reference_on(dir, server.port())));
    config["agents"][0]["restart"] = "on-failure";
    const auto file = dir.write_json("restart.json", config);
    child_process p({maf_binary().string(), "run", file.string(), "--out", (dir.path() / "r").string()});
    const auto first = worker_processes(p.pid(), 3);
    ASSERT_EQ(first.size(), 3U) << p.err();
    const pid_t agent = process_of(first, "agents[0]");
    ASSERT_GT(agent, 0);
    ::kill(agent, SIGKILL);
    ASSERT_TRUE(eventually([&] { return p.err().find("restarting it (1 of 3)") != std::string::npos; })) << p.err();
    const auto again = worker_processes(p.pid(), 3);
    ASSERT_EQ(again.size(), 3U) << p.err();
    p.signal(SIGTERM);
    const int status = p.wait(10s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << p.err();
    expect_gone(again);
}

TEST(process_workers, redis_killed_mid_run_stops_with_a_clear_message_and_intact_records) {
    auto server = std::make_unique<redis_server>();
    temp_dir dir;
    const auto config = reference_on(dir, server->port(), {{"reconnect_timeout_s", 1}});
    child_process p({maf_binary().string(), "run", config.string(), "--out", (dir.path() / "r").string()});
    const auto children = worker_processes(p.pid(), 3);
    ASSERT_EQ(children.size(), 3U) << p.err();
    const auto csv = dir.path() / "r" / "hello_world.csv";
    ASSERT_TRUE(eventually([&] { return line_count(csv) >= 3; }));
    const auto before = read_file(csv);
    server->kill();
    const int status = p.wait(30s);
    ASSERT_TRUE(WIFEXITED(status)) << "the run must stop by itself";
    EXPECT_EQ(WEXITSTATUS(status), 1);
    EXPECT_NE(p.err().find("lost the Redis server at localhost:"), std::string::npos) << p.err();
    expect_gone(children);
    const auto after = read_file(csv);
    EXPECT_EQ(after.substr(0, before.size()), before) << "records written before the loss are intact";
    EXPECT_EQ(after.back(), '\n') << "no half-written line";
    const auto summary = json::parse(read_file(dir.path() / "r" / "summary.json"));
    EXPECT_EQ(summary["unreported"].size(), 3U) << "the components whose statistics were lost are named: " << summary;
}

TEST(process_workers, a_foreign_value_in_the_run_keys_is_skipped_and_named_in_the_log) {
    redis_server server;
    temp_dir dir;
    const auto config = reference_on(dir, server.port());
    child_process p(
        {maf_binary().string(), "run", config.string(), "--out", (dir.path() / "r").string(), "--duration", "4"});
    ASSERT_TRUE(eventually([&] { return line_count(dir.path() / "r" / "hello_world.csv") >= 2; }));
    redisContext* raw = redisConnect("127.0.0.1", server.port());
    auto* keys = static_cast<redisReply*>(redisCommand(raw, "KEYS maf:*:state:*"));
    ASSERT_GT(keys->elements, 0U);
    for (std::size_t i = 0; i < keys->elements; ++i) {
        freeReplyObject(redisCommand(raw, "HSET %s intruder %s", keys->element[i]->str, "not json"));
    }
    freeReplyObject(keys);
    redisFree(raw);
    const int status = p.wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "a foreign value does not end the run: " << p.err();
    EXPECT_NE(read_file(dir.path() / "r" / "maf.log").find("skipping the state of \"intruder\" in maf:"),
              std::string::npos)
        << read_file(dir.path() / "r" / "maf.log");
}

TEST(process_workers, a_root_killed_with_sigkill_leaves_keys_that_expire) {
    redis_server server;
    temp_dir dir;
    // Twice the components' period of 1 s: with a TTL of one period, the environment's key expires just before each
    // publish, and a logger whose clock started within milliseconds of the environment's read it then, every
    // second, and missed its lines.
    const auto config = reference_on(dir, server.port(), {{"key_ttl_s", 2}});
    child_process p({maf_binary().string(), "run", config.string(), "--out", (dir.path() / "r").string()});
    const auto children = worker_processes(p.pid(), 3);
    ASSERT_EQ(children.size(), 3U) << p.err();
    ASSERT_TRUE(eventually([&] { return line_count(dir.path() / "r" / "hello_world.csv") >= 3; }));
    EXPECT_GT(server.key_count(), 0);
    p.signal(SIGKILL);
    p.wait();
    EXPECT_TRUE(eventually([&] { return server.key_count() == 0; }, 5s)) << server.key_count() << " keys left";
}

TEST(process_workers, redis_unreachable_at_start_names_host_port_and_the_fix) {
    temp_dir dir;
    const int port = free_port();
    const auto config = reference_on(dir, port);
    const auto r = run_maf({"run", config.string(), "--out", (dir.path() / "r").string()}, {}, 20s);
    EXPECT_EQ(r.exit_code, 2) << "a start-up error, as the exit statuses say: " << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "r")) << "no run directory for a run that never started";
    EXPECT_NE(r.err.find("localhost:" + std::to_string(port)), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("redis-server --port " + std::to_string(port)), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("started as process"), std::string::npos) << "nothing was started";
}

}  // namespace
}  // namespace maf::test
