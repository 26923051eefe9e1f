// Hosts on real machines of their own: network namespaces joined by a bridge make three hosts on the test
// machine. Redis and the root in the first, a `maf host` in each of the others.

#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <map>
#include <set>
#include <sstream>

#include "support.hpp"

namespace maf::test {
namespace {

using namespace std::chrono_literals;

/// Three network namespaces: "r" (10.77.0.1, with the bridge), "b" (.2) and "c" (.3), each joined to the bridge
/// by a veth pair. Removed, with every process left in them, at the end.
class netns_lab {
public:
    netns_lab() {
        const std::string tag = std::to_string(getpid());
        for (const char* n : {"r", "b", "c"}) {
            names_[n] = "maf" + tag + n;
        }
        if (!sh("ip netns add " + names_["r"])) {
            return;  // not permitted here: `ok()` says so
        }
        ok_ = true;
        const std::string r = names_["r"];
        ok_ = sh("ip netns add " + names_["b"]) && sh("ip netns add " + names_["c"]) &&
              sh(in("r", "ip link set lo up")) && sh(in("r", "ip link add br0 type bridge")) &&
              sh(in("r", "ip addr add 10.77.0.1/24 dev br0")) && sh(in("r", "ip link set br0 up"));
        int address = 2;
        for (const char* n : {"b", "c"}) {
            const std::string host_end = std::string("v") + n;
            ok_ = ok_ && sh(in("r", "ip link add " + host_end + " type veth peer name eth0 netns " + names_[n])) &&
                  sh(in("r", "ip link set " + host_end + " master br0")) &&
                  sh(in("r", "ip link set " + host_end + " up")) && sh(in(n, "ip link set lo up")) &&
                  sh(in(n, "ip addr add 10.77.0." + std::to_string(address++) + "/24 dev eth0")) &&
                  sh(in(n, "ip link set eth0 up"));
        }
    }
    netns_lab(const netns_lab&) = delete;
    netns_lab& operator=(const netns_lab&) = delete;
    ~netns_lab() {
        for (const auto& [n, name] : names_) {
            sh("ip netns pids " + name + " 2>/dev/null | xargs -r kill -9");
            sh("ip netns del " + name + " 2>/dev/null");
        }
    }

    [[nodiscard]] bool ok() const noexcept { return ok_; }
    /// `command` run in namespace `n`, as argv.
    [[nodiscard]] std::vector<std::string> exec(const std::string& n, std::vector<std::string> command) {
        command.insert(command.begin(), {"ip", "netns", "exec", names_.at(n)});
        return command;
    }
    /// Kills every process of namespace `n` at once, as a machine that dies.
    void kill_all(const std::string& n) { sh("ip netns pids " + names_.at(n) + " | xargs -r kill -9"); }
    /// Takes the bridge's link to host `n` down: its machine is cut off.
    void cut(const std::string& n) { EXPECT_TRUE(sh(in("r", "ip link set v" + n + " down"))); }

private:
    static bool sh(const std::string& command) { return std::system(command.c_str()) == 0; }
    [[nodiscard]] std::string in(const std::string& n, const std::string& command) {
        return "ip netns exec " + names_.at(n) + " " + command;
    }

    std::map<std::string, std::string> names_;
    bool ok_ = false;
};

/// 1,000 decision-only drones in 4 shards over hosts b and c, recorded by a PositionLogger in the root.
json across_hosts(unsigned drones = 1000) {
    const json area = {{"x_min", -12}, {"x_max", 12}, {"y_min", -12}, {"y_max", 12}};
    return {
        {"run", {{"name", "hosts"}, {"seed", 3}, {"host_timeout_s", 20}}},
        {"communicators",
         json::array(
             {{{"class_name", "RedisCommunicator"},
               {"params",
                {{"config", {{"host", "10.77.0.1"}, {"port", 6400}, {"password_env", "MAF_TEST_REDIS_PASSWORD"}}}}}}})},
        {"environments",
         json::array({{{"class_name", "FieldModulationEnvironment"},
                       {"params",
                        {{"config",
                          {{"space_limit", area},
                           {"modulations",
                            {{"uniform",
                              {{"count", 200}, {"x_min", -10}, {"x_max", 10}, {"y_min", -10}, {"y_max", 10}}}}}}}}}}})},
        {"agents", json::array({{{"class_name", "VirtualDrone2D"},
                                 {"count", drones},
                                 {"worker", "Process"},
                                 {"processes", 4},
                                 {"hosts", {"b", "c"}},
                                 {"params",
                                  {{"config",
                                    {{"agent_id", "d{i}"},
                                     {"record_field", false},
                                     {"publish_field", false},
                                     {"initial_position", {{"uniform", area}}}}},
                                   {"controller", {{"class_name", "HillClimbingController"}}}}}}})},
        {"log_handlers", json::array({{{"class_name", "PositionLogger"}}})}};
}

/// The drones of positions.csv, and whether it ends in a newline.
std::set<std::string> drones_in(const std::filesystem::path& run) {
    std::set<std::string> ids;
    for (const auto& row : csv_rows(run / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        ids.insert(row[1]);
    }
    return ids;
}

/// The lab with Redis in "r" and `maf host` in "b" and "c"; skips the test where namespaces are not permitted.
class hosts : public ::testing::Test {
protected:
    void SetUp() override {
        if (!lab_.ok()) {
            GTEST_SKIP() << "network namespaces are not permitted here (needs root and `ip netns`): hosts tests "
                            "skipped";
        }
        // Bound to the lab's network and with a password, as docs/distributed.md says to run it.
        setenv("MAF_TEST_REDIS_PASSWORD", "lab-secret", 1);
        redis_ = std::make_unique<child_process>(
            lab_.exec("r", {"redis-server", "--port", "6400", "--bind", "10.77.0.1", "--requirepass", "lab-secret",
                            "--save", "", "--appendonly", "no"}));
        ASSERT_TRUE(eventually([&] {
            return run_command(lab_.exec("r", {"redis-cli", "-h", "10.77.0.1", "-p", "6400", "-a", "lab-secret",
                                               "--no-auth-warning", "ping"}))
                       .out == "PONG\n";
        })) << redis_->err();
        for (const char* n : {"b", "c"}) {
            hosts_.push_back(std::make_unique<child_process>(
                lab_.exec(n, {maf_binary().string(), "host", "--redis", "10.77.0.1:6400", "--password-env",
                              "MAF_TEST_REDIS_PASSWORD", "--name", n, "--dir", (dir_.path() / n).string()})));
        }
    }

    /// The root, in "r".
    [[nodiscard]] std::unique_ptr<child_process> root(const json& config, std::vector<std::string> extra = {}) {
        std::vector<std::string> args{maf_binary().string(), "run", dir_.write_json("hosts.json", config).string(),
                                      "--out", out().string()};
        args.insert(args.end(), extra.begin(), extra.end());
        return std::make_unique<child_process>(lab_.exec("r", args));
    }
    [[nodiscard]] std::filesystem::path out() const { return dir_.path() / "run"; }

    /// Waits until every drone has rows, then returns.
    void wait_for_every_drone(child_process& p) {
        ASSERT_TRUE(eventually(
            [&] {
                // The logger makes the file, then writes its header: an empty file is not read yet.
                const auto file = out() / "positions.csv";
                return std::filesystem::exists(file) && std::filesystem::file_size(file) > 0 &&
                       drones_in(out()).size() == 1000U;
            },
            40s))
            << p.err();
    }

    netns_lab lab_;
    temp_dir dir_;
    std::unique_ptr<child_process> redis_;
    std::vector<std::unique_ptr<child_process>> hosts_;
};

TEST_F(hosts, a_thousand_drones_run_on_two_hosts_and_their_logs_land_in_the_run_directory) {
    auto p = root(across_hosts(), {"--duration", std::to_string(4 * time_scale())});
    const int status = p->wait(60s);
    ASSERT_TRUE(WIFEXITED(status));
    ASSERT_EQ(WEXITSTATUS(status), 0) << p->err();
    EXPECT_EQ(drones_in(out()).size(), 1000U);
    for (const char* n : {"b", "c"}) {
        const auto log = read_file(out() / "hosts" / (std::string(n) + ".log"));
        EXPECT_NE(log.find("shard"), std::string::npos) << n << "'s log: " << log;
    }
    EXPECT_NE(p->err().find("host b runs agents[0] shard 1 of 4"), std::string::npos) << p->err();
    EXPECT_NE(p->err().find("host c runs agents[0] shard 2 of 4"), std::string::npos) << p->err();
    const auto summary = json::parse(read_file(out() / "summary.json"));
    EXPECT_TRUE(summary["unreported"].empty()) << summary["unreported"];
}

TEST_F(hosts, a_host_whose_processes_are_killed_ends_the_run_within_3_s_naming_it) {
    auto p = root(across_hosts());
    wait_for_every_drone(*p);
    const auto killed = std::chrono::steady_clock::now();
    lab_.kill_all("c");
    EXPECT_TRUE(
        eventually([&] { return p->err().find("stopping: host c failed: no heartbeat") != std::string::npos; }, 3s))
        << "the root must notice within 3 s: " << p->err();
    const int status = p->wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    std::cerr << "the run stopped " << std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count()
              << " s after host c was killed\n";
    EXPECT_NE(p->err().find("it ran agents[0] shard 2 of 4"), std::string::npos) << p->err();
    EXPECT_EQ(drones_in(out()).size(), 1000U) << "every drone's rows up to the failure";
    EXPECT_EQ(read_file(out() / "positions.csv").back(), '\n');
}

TEST_F(hosts, a_link_taken_down_ends_the_run_within_3_s_naming_the_host) {
    auto p = root(across_hosts());
    wait_for_every_drone(*p);
    lab_.cut("b");
    EXPECT_TRUE(
        eventually([&] { return p->err().find("stopping: host b failed: no heartbeat") != std::string::npos; }, 3s))
        << p->err();
    const int status = p->wait(40s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    EXPECT_NE(p->err().find("it ran agents[0] shard 1 of 4"), std::string::npos) << p->err();
    EXPECT_EQ(drones_in(out()).size(), 1000U);
}

TEST_F(hosts, sigint_on_the_root_stops_the_components_of_every_host) {
    auto p = root(across_hosts());
    wait_for_every_drone(*p);
    p->signal(SIGINT);
    const int status = p->wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << p->err();
    const auto summary = json::parse(read_file(out() / "summary.json"));
    EXPECT_EQ(summary["components"].size(), 1002U) << "every drone on the hosts reported after stopping";
    for (const auto& h : hosts_) {
        EXPECT_TRUE(eventually([&] { return children_of(h->pid()).empty(); }, 5s))
            << "a host keeps no worker of a stopped run";
        EXPECT_TRUE(h->running()) << "and stays, for the next run";
    }
}

TEST_F(hosts, the_shards_of_a_dead_host_restart_on_another_when_they_may) {
    json config = across_hosts();
    config["agents"][0]["restart"] = "on-failure";
    auto p = root(config);
    wait_for_every_drone(*p);
    lab_.kill_all("c");
    ASSERT_TRUE(eventually([&] { return p->err().find("restarting") != std::string::npos; }, 5s)) << p->err();
    EXPECT_NE(p->err().find("host c went silent (no heartbeat for 2 s); restarting agents[0] shard 2 of 4"),
              std::string::npos)
        << p->err();
    ASSERT_TRUE(eventually([&] { return children_of(hosts_[0]->pid()).size() == 4U; }, 10s))
        << "host b runs its own shards and c's";
    p->signal(SIGINT);
    const int status = p->wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << p->err();
    EXPECT_EQ(drones_in(out()).size(), 1000U);
}

TEST_F(hosts, under_the_virtual_clock_two_hosts_record_what_one_process_records) {
    json config = across_hosts(40);
    auto& drone = config["agents"][0]["params"]["config"];
    drone["record_field"] = true;  // published, as by default: they made sharded records differ
    drone["publish_field"] = true;
    config["agents"][0]["hosts"] = "*";  // spread over the hosts that joined
    auto p = root(config, {"--clock", "virtual", "--duration", "3"});
    const int status = p->wait(120s);
    ASSERT_TRUE(WIFEXITED(status));
    ASSERT_EQ(WEXITSTATUS(status), 0) << p->err();
    json alone = config;
    alone.erase("communicators");
    alone["agents"][0].erase("worker");
    alone["agents"][0].erase("processes");
    alone["agents"][0].erase("hosts");
    const auto here = dir_.path() / "alone";
    const auto r = run_maf({"run", dir_.write_json("alone.json", alone).string(), "--clock", "virtual", "--duration",
                            "3", "--out", here.string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto recorded = read_file(out() / "positions.csv");
    EXPECT_GT(std::count(recorded.begin(), recorded.end(), '\n'), 40 * 29);
    EXPECT_TRUE(recorded == read_file(here / "positions.csv")) << "the records differ between hosts and one process";
}

TEST_F(hosts, a_host_that_never_joins_is_named_after_the_timeout) {
    json config = across_hosts(10);
    config["agents"][0]["hosts"] = json::array({"b", "nowhere"});
    config["run"]["host_timeout_s"] = 1;
    auto p = root(config, {"--duration", "5"});
    const int status = p->wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    EXPECT_NE(p->err().find("these hosts did not join: nowhere within 1 s"), std::string::npos) << p->err();
}

}  // namespace
}  // namespace maf::test
