// Shards on a real redis-server: an entry spread over worker processes, in real time and under the virtual
// clock, where the records must be those of the same experiment run in one process.

#include <gtest/gtest.h>

#include <signal.h>

#include <fstream>
#include <map>

#include <sstream>

#include <fmt/format.h>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

/// A swarm of `drones` hill climbers around points of interest (experiments/swarm_20.json, smaller), recorded
/// by a PositionLogger and the fields of d1 and d5 by FieldStateLoggers, in the root. With a `port`, the drones run on
/// Redis in `processes` shards; without, in the root on the MemoryCommunicator.
json swarm(unsigned drones, std::optional<int> port, unsigned processes = 3) {
    json agents = {
        {"class_name", "VirtualDrone2D"},
        {"count", drones},
        {"params",
         {{"config",
           {{"agent_id", "d{i}"},
            {"neighbour_amplitude", -1.5},
            {"field_size", 21},
            {"publish_field", true},
            {"initial_position", {{"uniform", {{"x_min", -2}, {"x_max", 2}, {"y_min", -2}, {"y_max", 2}}}}}}},
          {"controller", {{"class_name", "HillClimbingController"}}}}}};
    json config = {
        {"run", {{"name", "shards"}, {"seed", 7}}},
        {"environments",
         json::array({{{"class_name", "FieldModulationEnvironment"},
                       {"params",
                        {{"config",
                          {{"space_limit", {{"x_min", -2.5}, {"x_max", 2.5}, {"y_min", -2.5}, {"y_max", 2.5}}},
                           {"modulations",
                            {{"uniform", {{"count", 6}, {"x_min", -2}, {"x_max", 2}, {"y_min", -2}, {"y_max", 2}}}}},
                           {"rotation_center", {{"x", 0}, {"y", 0}}},
                           {"theta", 1.0}}}}}}})},
        {"log_handlers",
         json::array({{{"class_name", "PositionLogger"}},
                      {{"class_name", "FieldStateLogger"}, {"params", {{"config", {{"agent_id", "d1"}}}}}},
                      {{"class_name", "FieldStateLogger"}, {"params", {{"config", {{"agent_id", "d5"}}}}}}})}};
    if (port) {
        config["communicators"] =
            json::array({{{"class_name", "RedisCommunicator"}, {"params", {{"config", {{"port", *port}}}}}}});
        agents["worker"] = "Process";
        agents["processes"] = processes;
    }
    config["agents"] = json::array({agents});
    return config;
}

/// The rows of positions.csv per agent id.
std::map<std::string, std::size_t> rows_per_agent(const std::filesystem::path& run) {
    std::map<std::string, std::size_t> rows;
    for (const auto& row : csv_rows(run / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        ++rows[row[1]];
    }
    return rows;
}

TEST(shards, an_entry_over_three_processes_steps_every_drone_and_reports_each) {
    redis_server server;
    temp_dir dir;
    const auto config = dir.write_json("shards.json", swarm(12, server.port()));
    const auto out = dir.path() / "r";
    const double seconds = 3 * time_scale();
    child_process p(
        {maf_binary().string(), "run", config.string(), "--duration", std::to_string(seconds), "--out", out.string()});
    const auto workers = worker_processes(p.pid(), 3);
    ASSERT_EQ(workers.size(), 3U) << "one process per shard, not per drone: " << p.err();
    const int status = p.wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    ASSERT_EQ(WEXITSTATUS(status), 0) << p.err();
    EXPECT_NE(p.err().find("agents[0] shard 2 of 3 (4 components: agents[0]#4 (VirtualDrone2D \"d4\") to agents[0]#7 "
                           "(VirtualDrone2D \"d7\")) started as process"),
              std::string::npos)
        << p.err();
    const auto rows = rows_per_agent(out);
    ASSERT_EQ(rows.size(), 12U);
    for (const auto& [id, n] : rows) {
        EXPECT_GE(static_cast<double>(n), 5 * seconds) << id << " stepped at 10 Hz for " << seconds << " s";
    }
    // The clocks start together once every shard is ready: each drone is in the logger's first few rows.
    EXPECT_NE(p.err().find("3 worker processes ready after"), std::string::npos) << p.err();
    std::map<std::string, double> first;
    for (const auto& row : csv_rows(out / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        first.try_emplace(row[1], std::stod(row[0]));
    }
    for (const auto& [id, t] : first) {
        EXPECT_LE(t, 0.5 * time_scale()) << id << " first logged at " << t << " s";
    }
    const auto summary = json::parse(read_file(out / "summary.json"));
    EXPECT_EQ(summary["components"].size(), 16U) << "each drone of each shard reported, with the environment and "
                                                    "the loggers: "
                                                 << summary;
    EXPECT_TRUE(summary["unreported"].empty());
    EXPECT_EQ(server.key_count(), 0);
}

TEST(shards, a_killed_shard_ends_the_run_naming_it_and_its_drones_and_the_records_hold_every_row_so_far) {
    redis_server server;
    temp_dir dir;
    const auto config = dir.write_json("shards.json", swarm(12, server.port()));
    const auto out = dir.path() / "r";
    child_process p({maf_binary().string(), "run", config.string(), "--out", out.string()});
    const auto workers = worker_processes(p.pid(), 3);
    ASSERT_EQ(workers.size(), 3U) << p.err();
    ASSERT_TRUE(eventually([&] {
        return std::filesystem::exists(out / "positions.csv") &&
               std::filesystem::file_size(out / "positions.csv") > 30 && rows_per_agent(out).size() == 12U;
    })) << p.err();
    pid_t second = -1;
    for (const pid_t w : workers) {
        if (read_file("/proc/" + std::to_string(w) + "/cmdline").find("shard 2 of 3") != std::string::npos) {
            second = w;
        }
    }
    ASSERT_GT(second, 0);
    ::kill(second, SIGKILL);
    const int status = p.wait(15s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    EXPECT_NE(p.err().find("agents[0] shard 2 of 3 (4 components: agents[0]#4 (VirtualDrone2D \"d4\") to "
                           "agents[0]#7 (VirtualDrone2D \"d7\")) failed: its process " +
                           std::to_string(second) + " was killed by signal 9"),
              std::string::npos)
        << p.err();
    const auto text = read_file(out / "positions.csv");
    EXPECT_EQ(text.back(), '\n');
    EXPECT_EQ(rows_per_agent(out).size(), 12U);
    const auto summary = json::parse(read_file(out / "summary.json"));
    EXPECT_EQ(summary["unreported"].size(), 4U) << "the dead shard's drones: " << summary;
}

/// The bytes of every record of the run in `run` (positions, field frames and their index), by file.
std::map<std::string, std::string> records_of(const std::filesystem::path& run) {
    std::map<std::string, std::string> out;
    out["positions.csv"] = read_file(run / "positions.csv");
    for (const auto& f : std::filesystem::directory_iterator(run / "fields")) {
        out["fields/" + f.path().filename().string()] = read_file(f.path());
    }
    return out;
}

TEST(shards, under_the_virtual_clock_shards_record_what_one_process_records_byte_for_byte) {
    redis_server server;
    temp_dir dir;
    const auto run = [&](const std::string& name, const json& config) {
        const auto out = dir.path() / name;
        const auto r = run_maf({"run", dir.write_json(name + ".json", config).string(), "--clock", "virtual",
                                "--duration", "4", "--out", out.string()});
        EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
        return records_of(out);
    };
    const auto one = run("one", swarm(9, std::nullopt));
    ASSERT_EQ(one.size(), 1 + 2 * 2U) << "positions, and two drones' frames and their index";
    EXPECT_GT(std::count(one.at("positions.csv").begin(), one.at("positions.csv").end(), '\n'), 9 * 35)
        << "every drone recorded at every tick";
    const auto shards = run("shards", swarm(9, server.port()));
    for (const auto& [file, bytes] : one) {
        ASSERT_TRUE(shards.contains(file)) << file;
        EXPECT_TRUE(shards.at(file) == bytes) << file << " differs between one process and three shards";
    }
    EXPECT_EQ(shards, run("again", swarm(9, server.port()))) << "a rerun of the shards records the same";
    json packed = swarm(9, server.port(), 2);
    packed["communicators"][0]["params"]["config"]["encoding"] = "msgpack";
    EXPECT_EQ(one, run("packed", packed)) << "two shards, states in MessagePack";
    json per_component = swarm(9, std::nullopt);
    per_component["run"]["blocks"] = false;
    EXPECT_EQ(one, run("per_component", per_component)) << "one process, each drone a component of its own";
    EXPECT_EQ(server.key_count(), 0);
}

TEST(shards, a_redis_acl_user_limited_to_maf_keys_runs_shards_as_the_default_user_does) {
    redis_server server(0, redis_acl_options("acl-secret"));
    setenv("MAF_TEST_ACL_PASSWORD", "acl-secret", 1);
    temp_dir dir;
    const auto as_maf = [&](unsigned processes) {
        json config = swarm(9, server.port(), processes);
        config["communicators"][0]["params"]["config"].update(
            {{"user", "maf"}, {"password_env", "MAF_TEST_ACL_PASSWORD"}});
        return config;
    };
    const auto run = [&](const std::string& name, const json& config, const std::string& clock) {
        const auto out = dir.path() / name;
        const auto r = run_maf({"run", dir.write_json(name + ".json", config).string(), "--clock", clock, "--duration",
                                "2", "--out", out.string()});
        EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
        return out;
    };
    const auto one = records_of(run("one", swarm(9, std::nullopt), "virtual"));
    EXPECT_EQ(records_of(run("virtual", as_maf(3), "virtual")), one) << "shards as the ACL user record the same";
    EXPECT_EQ(rows_per_agent(run("realtime", as_maf(2), "realtime")).size(), 9U);
    const auto denied = run_command({"redis-cli", "-p", std::to_string(server.port()), "--user", "maf", "--pass",
                                     "acl-secret", "--no-auth-warning", "SET", "elsewhere", "1"});
    EXPECT_NE(denied.out.find("NOPERM"), std::string::npos) << "the user reaches a key outside maf: " << denied.out;
    json nobody = swarm(9, server.port(), 3);
    const auto refused = run_maf({"run", dir.write_json("nobody.json", nobody).string(), "--clock", "virtual",
                                  "--duration", "2", "--out", (dir.path() / "nobody").string()});
    EXPECT_EQ(refused.exit_code, 2) << refused.err;
    EXPECT_NE(refused.err.find("NOAUTH"), std::string::npos) << "the default user is off: " << refused.err;
}

TEST(shards, shards_reach_redis_through_stunnel_as_docs_security_says_and_the_wire_is_tls) {
    // hiredis 0.14 has no TLS: the connections go through stunnel, a server end beside Redis and a client end
    // on each machine that verifies the server's certificate, configured as docs/security.md says.
    redis_server server(0, redis_acl_options("tls-secret"));
    setenv("MAF_TEST_TLS_PASSWORD", "tls-secret", 1);
    temp_dir dir;
    const auto cert = dir.path() / "cert.pem";
    const auto key = dir.path() / "key.pem";
    const auto made =
        run_command({"openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1",
                     "-addext", "subjectAltName=IP:127.0.0.1", "-keyout", key.string(), "-out", cert.string()});
    ASSERT_EQ(made.exit_code, 0) << made.err;
    const int tls_port = free_port();
    int local_port = free_port();
    while (local_port == tls_port) {
        local_port = free_port();
    }
    const auto server_conf = dir.path() / "server.conf";
    std::ofstream(server_conf) << fmt::format(
        "foreground = yes\npid =\n[redis]\naccept = 127.0.0.1:{}\nconnect = 127.0.0.1:{}\ncert = {}\nkey = {}\n",
        tls_port, server.port(), cert.string(), key.string());
    const auto client_conf = dir.path() / "client.conf";
    std::ofstream(client_conf) << fmt::format(
        "foreground = yes\npid =\n[redis]\nclient = yes\naccept = 127.0.0.1:{}\nconnect = 127.0.0.1:{}\n"
        "verifyChain = yes\nCAfile = {}\ncheckIP = 127.0.0.1\n",
        local_port, tls_port, cert.string());
    child_process server_end({"stunnel", server_conf.string()});
    child_process client_end({"stunnel", client_conf.string()});
    const auto ping = [&](int port) {
        return run_command({"redis-cli", "-p", std::to_string(port), "--user", "maf", "--pass", "tls-secret",
                            "--no-auth-warning", "PING"},
                           {}, 5s)
            .out;
    };
    ASSERT_TRUE(eventually([&] { return ping(local_port) == "PONG\n"; }, 10s)) << server_end.err() << client_end.err();
    EXPECT_NE(ping(tls_port), "PONG\n") << "the server end speaks TLS only";
    json config = swarm(9, local_port, 3);
    config["communicators"][0]["params"]["config"].update({{"user", "maf"}, {"password_env", "MAF_TEST_TLS_PASSWORD"}});
    const auto run = [&](const std::string& name, const json& c) {
        const auto out = dir.path() / name;
        const auto r = run_maf({"run", dir.write_json(name + ".json", c).string(), "--clock", "virtual", "--duration",
                                "2", "--out", out.string()});
        EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
        return records_of(out);
    };
    EXPECT_EQ(run("tunnelled", config), run("one", swarm(9, std::nullopt)))
        << "shards through the tunnel record what one process records";
}

TEST(shards, the_shipped_shards_experiment_records_what_one_process_records) {
    // experiments/swarm_shards.json as docs/distributed.md shows it, on this test's server, for 3 s.
    redis_server server;
    temp_dir dir;
    json config = json::parse(read_file(source_dir() / "experiments" / "swarm_shards.json"));
    ASSERT_EQ(config["agents"][0]["processes"], 4);
    config["communicators"][0]["params"]["config"]["port"] = server.port();
    json alone = config;
    alone.erase("communicators");
    alone["agents"][0].erase("worker");
    alone["agents"][0].erase("processes");
    alone["run"]["blocks"] = false;  // the reference: each drone a component of its own, the shards step blocks
    const auto run = [&](const std::string& name, const json& c) {
        const auto out = dir.path() / name;
        const auto r =
            run_maf({"run", dir.write_json(name + ".json", c).string(), "--duration", "3", "--out", out.string()});
        EXPECT_EQ(r.exit_code, 0) << name << ": " << r.err;
        return out;
    };
    const auto sharded = run("shards", config);
    EXPECT_EQ(rows_per_agent(sharded).size(), 200U);
    EXPECT_TRUE(read_file(sharded / "positions.csv") == read_file(run("alone", alone) / "positions.csv"));
}

TEST(shards, under_the_virtual_clock_a_killed_shard_ends_the_run_without_a_hang) {
    redis_server server;
    temp_dir dir;
    const auto config = dir.write_json("shards.json", swarm(12, server.port()));
    const auto out = dir.path() / "r";
    child_process p({maf_binary().string(), "run", config.string(), "--clock", "virtual", "--duration", "100000",
                     "--out", out.string()});
    const auto workers = worker_processes(p.pid(), 3);
    ASSERT_EQ(workers.size(), 3U) << p.err();
    ASSERT_TRUE(eventually([&] { return std::filesystem::exists(out / "positions.csv"); })) << p.err();
    ::kill(workers[0], SIGKILL);
    const int status = p.wait(15s);
    ASSERT_TRUE(WIFEXITED(status)) << "the root and the other shards stop waiting at the barrier";
    EXPECT_EQ(WEXITSTATUS(status), 1);
    EXPECT_NE(p.err().find("was killed by signal 9"), std::string::npos) << p.err();
    for (const pid_t w : workers) {
        EXPECT_TRUE(eventually([&] { return !process_exists(w); }, 5s)) << "worker " << w << " left behind";
    }
}

/// docs/state-encoding.md's reader of a live run, for either encoding.
constexpr std::string_view python_reader = R"(import json, sys, msgpack, redis
r = redis.Redis(port=int(sys.argv[1]))
def envelope(value):  # MessagePack's envelope is a map of two: its first byte is 0x82
    return msgpack.unpackb(value) if value[:1] == b"\x82" else json.loads(value)
for key in r.scan_iter("maf:*:state:drones"):
    for agent_id, value in r.hgetall(key).items():
        e = envelope(value)
        print(agent_id.decode(), e["type"], e["state"]["x"], e["state"]["y"])
)";

TEST(shards, python_reads_the_states_of_a_live_run_in_either_encoding) {
    redis_server server;
    temp_dir dir;
    const auto reader = dir.path() / "reader.py";
    std::ofstream(reader) << python_reader;
    for (const auto* encoding : {"json", "msgpack"}) {
        json config = swarm(6, server.port(), 2);
        config["communicators"][0]["params"]["config"]["encoding"] = encoding;
        const auto out = dir.path() / encoding;
        child_process run({maf_binary().string(), "run",
                           dir.write_json(std::string(encoding) + ".json", config).string(), "--out", out.string()});
        ASSERT_TRUE(eventually([&] {
            return std::filesystem::exists(out / "positions.csv") &&
                   std::filesystem::file_size(out / "positions.csv") > 30 && rows_per_agent(out).size() == 6U;
        })) << run.err();
        const auto r = run_command({"/usr/bin/python3", reader.string(), std::to_string(server.port())});
        EXPECT_EQ(r.exit_code, 0) << encoding << ": " << r.err;
        std::istringstream lines(r.out);
        std::size_t states = 0;
        for (std::string line; std::getline(lines, line);) {
            EXPECT_NE(line.find(" DroneState "), std::string::npos) << encoding << ": " << line;
            ++states;
        }
        EXPECT_EQ(states, 6U) << encoding << ": " << r.out;
        run.signal(SIGINT);
        EXPECT_EQ(run.wait(20s), 0) << run.err();
    }
}

}  // namespace
}  // namespace maf::test
