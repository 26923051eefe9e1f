// Hosts on real machines of their own: network namespaces joined by a bridge make three hosts on the test
// machine. Redis and the root in the first, a `maf host` in each of the others.

#include <gtest/gtest.h>

#include <signal.h>
#include <unistd.h>

#include <fstream>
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
        {"communicators", json::array({{{"class_name", "RedisCommunicator"},
                                        {"params",
                                         {{"config",
                                           {{"host", "10.77.0.1"},
                                            {"port", 6400},
                                            {"user", "maf"},
                                            {"password_env", "MAF_TEST_REDIS_PASSWORD"}}}}}}})},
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

constexpr std::string_view job_key = "lab-job-key-0123456789abcdef";

/// `body` signed with `key` for `purpose` and `host`, as docs/security.md says, by OpenSSL's own command line:
/// a job or a heartbeat that a root or host with the key would send.
std::string signed_by_openssl(const temp_dir& dir, std::string_view key, const std::string& purpose,
                              const std::string& host, const std::string& body) {
    const auto file = dir.path() / "to-sign";
    std::ofstream(file, std::ios::binary) << purpose << '\n' << host << '\n' << body;
    const auto r = run_command({"openssl", "dgst", "-sha256", "-hmac", std::string(key), "-r", file.string()});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return "maf-signed-1 " + r.out.substr(0, 64) + "\n" + body;
}

/// Seconds since the epoch, as a job's or a heartbeat's time.
std::int64_t now_s() {
    return std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

/// A job as the root sends one, for `host` (fields replaced by `changes`).
json a_job(const json& changes = json::object()) {
    json job{{"run_id", "hosts-0123456789abcdef"},
             {"config", across_hosts(2)},
             {"processes", {"agents[0] shard 1 of 4"}},
             {"log_level", "info"},
             {"experiment", "hosts"},
             {"job_id", "00112233445566778899aabbccddeeff"},
             {"issued", now_s()}};
    job.update(changes);
    return job;
}

/// The lab with Redis in "r" and `maf host` in "b" and "c"; skips the test where namespaces are not permitted.
class hosts : public ::testing::Test {
protected:
    void SetUp() override {
        if (!lab_.ok()) {
            GTEST_SKIP() << "network namespaces are not permitted here (needs root and `ip netns`): hosts tests "
                            "skipped";
        }
        // Bound to the lab's network, and logged in to as the ACL user of docs/security.md: the root and the
        // hosts share a job key.
        setenv("MAF_TEST_REDIS_PASSWORD", "lab-secret", 1);
        setenv("MAF_JOB_KEY", std::string(job_key).c_str(), 1);
        std::vector<std::string> server{"redis-server", "--port", "6400",         "--bind", "10.77.0.1",
                                        "--save",       "",       "--appendonly", "no"};
        for (auto& option : redis_acl_options("lab-secret")) {
            server.push_back(std::move(option));
        }
        redis_ = std::make_unique<child_process>(lab_.exec("r", server));
        ASSERT_TRUE(eventually([&] {
            return run_command(lab_.exec("r", {"redis-cli", "-h", "10.77.0.1", "-p", "6400", "--user", "maf", "--pass",
                                               "lab-secret", "--no-auth-warning", "ping"}))
                       .out == "PONG\n";
        })) << redis_->err();
        for (const char* n : {"b", "c"}) {
            hosts_.push_back(std::make_unique<child_process>(lab_.exec(n, host_command(n))));
        }
    }

    /// `maf host` for host `name`, as docs/security.md says to run it.
    [[nodiscard]] std::vector<std::string> host_command(const std::string& name) const {
        return {maf_binary().string(),
                "host",
                "--redis",
                "10.77.0.1:6400",
                "--user",
                "maf",
                "--password-env",
                "MAF_TEST_REDIS_PASSWORD",
                "--name",
                name,
                "--dir",
                (dir_.path() / name).string()};
    }
    /// redis-cli on the lab's server as the ACL user, in "r"; its output.
    std::string redis(std::vector<std::string> args) {
        args.insert(args.begin(), {"redis-cli", "-h", "10.77.0.1", "-p", "6400", "--user", "maf", "--pass",
                                   "lab-secret", "--no-auth-warning", "--raw"});
        const auto r = run_command(lab_.exec("r", args));
        EXPECT_EQ(r.exit_code, 0) << r.err;
        return r.out;
    }
    /// Pushes `text`, byte for byte, onto the job queue of host `name`, as anyone who can write to Redis can.
    void push_job(const std::string& name, const std::string& text) {
        const auto file = dir_.path() / "job";
        std::ofstream(file, std::ios::binary) << text;
        const auto r = run_command(lab_.exec(
            "r", {"sh", "-c",
                  "redis-cli -h 10.77.0.1 -p 6400 --user maf --pass lab-secret --no-auth-warning -x RPUSH maf:hosts:" +
                      name + ":jobs < " + file.string()}));
        ASSERT_EQ(r.exit_code, 0) << r.err;
    }
    /// The log of host `name` (in its --dir).
    [[nodiscard]] std::string host_log(const std::string& name) const {
        return read_file(dir_.path() / name / "host.log");
    }
    /// How many jobs host `name` has refused.
    [[nodiscard]] std::size_t refusals(const std::string& name) const {
        const auto log = host_log(name);
        std::size_t n = 0;
        for (auto at = log.find("refused a job"); at != std::string::npos; at = log.find("refused a job", at + 1)) {
            ++n;
        }
        return n;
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

TEST_F(hosts, a_job_pushed_by_hand_runs_nothing_and_the_host_serves_on) {
    // The probe's job: a PythonController that is subprocess.Popen, run by whoever can write to Redis.
    const auto marker = dir_.path() / "ran";
    json config = across_hosts(2);
    config["agents"][0]["params"]["controller"] = {
        {"class_name", "PythonController"},
        {"params", {{"module", "subprocess"}, {"class", "Popen"}, {"args", {"sh", "-c", "id > " + marker.string()}}}}};
    const std::string body = a_job({{"config", config}}).dump();
    push_job("b", body);                                                                 // not signed
    push_job("b", signed_by_openssl(dir_, "another-key-0123456789", "job", "b", body));  // another key
    push_job("b", signed_by_openssl(dir_, job_key, "job", "c", body));                   // signed for host c
    ASSERT_TRUE(eventually([&] { return refusals("b") == 3U; }, 10s)) << host_log("b");
    EXPECT_NE(host_log("b").find("it is not signed with this host's job key for host b"), std::string::npos)
        << host_log("b");
    std::this_thread::sleep_for(1s);
    EXPECT_FALSE(std::filesystem::exists(marker)) << "the forged job ran";
    EXPECT_FALSE(std::filesystem::exists(dir_.path() / "b" / "hosts")) << "a forged job made a run directory";
    auto p = root(across_hosts(10), {"--duration", std::to_string(2 * time_scale())});
    const int status = p->wait(60s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << "the host serves a real run after refusing the forged ones: " << p->err();
}

TEST_F(hosts, signed_jobs_of_the_wrong_shape_or_names_write_nothing_outside_the_host_directory) {
    // Signed with the key, as the probe's messages: names that escape --dir, a run id of the wrong type, no
    // processes, a stale issue time, a log level that is not one.
    const std::vector<json> bad{{{"experiment", "../../ESCAPED"}},
                                {{"experiment", (dir_.path() / "ESCAPED").string()}, {"run_id", ""}},
                                {{"run_id", 5}},
                                {{"run_id", "../x"}},
                                {{"processes", json::array()}},
                                {{"issued", 1}},
                                {{"log_level", "loud"}}};
    for (const auto& changes : bad) {
        push_job("b", signed_by_openssl(dir_, job_key, "job", "b", a_job(changes).dump()));
    }
    push_job("b", signed_by_openssl(dir_, job_key, "job", "b", "{\"run_id\": [[[[[[[[[[[[[[[[[[[[[[[["));
    ASSERT_TRUE(eventually([&] { return refusals("b") == bad.size() + 1; }, 10s)) << host_log("b");
    EXPECT_NE(host_log("b").find("is not a plain name"), std::string::npos) << host_log("b");
    EXPECT_NE(host_log("b").find("(a replay, or this machine's clock is off"), std::string::npos) << host_log("b");
    EXPECT_NE(host_log("b").find("a field is missing or of the wrong type"), std::string::npos) << host_log("b");
    for (const auto& entry : std::filesystem::recursive_directory_iterator(dir_.path())) {
        EXPECT_EQ(entry.path().filename().string().find("ESCAPED"), std::string::npos) << entry.path();
    }
    EXPECT_EQ(redis({"EXISTS", "maf:hosts:b"}), "1\n") << "host b beats on";
    EXPECT_TRUE(hosts_[0]->running()) << hosts_[0]->err();
}

TEST_F(hosts, a_job_over_the_cap_is_refused_before_it_is_parsed) {
    const std::string huge = signed_by_openssl(dir_, job_key, "job", "b",
                                               a_job({{"padding", std::string(std::size_t{60} << 20, 'x')}}).dump());
    push_job("b", huge);
    ASSERT_TRUE(eventually([&] { return refusals("b") == 1U; }, 20s)) << host_log("b");
    EXPECT_NE(host_log("b").find("larger than the 8 MiB a job may be"), std::string::npos) << host_log("b");
    // The probe's 60 MB job took 1.18 GB, 20 times its size, to parse; read and refused, it takes the host a few
    // times its size (194 MiB here, 468 MiB under AddressSanitizer, which keeps freed memory in quarantine).
    std::ifstream status("/proc/" + std::to_string(hosts_[0]->pid()) + "/status");
    std::string line;
    while (std::getline(status, line) && !line.starts_with("VmHWM:")) {
    }
    std::cerr << "host b's peak memory after a 60 MiB job: " << line << '\n';
    ASSERT_TRUE(line.starts_with("VmHWM:")) << "the host's status has no VmHWM";
    EXPECT_LT(std::stol(line.substr(6)), 10 * 60L << 10) << "kB: more than 10 times the job";
    EXPECT_EQ(redis({"EXISTS", "maf:hosts:b"}), "1\n") << "host b beats on";
}

TEST_F(hosts, a_replayed_job_is_refused_during_its_run_and_after) {
    // Host "d" is announced by hand (its heartbeat signed with the key) so that the root's job can be taken off
    // its queue, as anyone who can write to Redis can, and then pushed for a real `maf host --name d`, twice.
    json config = across_hosts(4);
    config["agents"][0]["processes"] = 1;
    config["agents"][0]["hosts"] = "d";
    auto p = root(config);
    const json beat{{"pid", 1}, {"cores", 1}, {"jobs", 0}, {"time", now_s()}};
    redis({"SET", "maf:hosts:d", signed_by_openssl(dir_, job_key, "host", "d", beat.dump()), "PX", "10000"});
    ASSERT_TRUE(eventually([&] { return redis({"EXISTS", "maf:hosts:d:jobs"}) == "1\n"; }, 20s)) << p->err();
    std::string job = redis({"LPOP", "maf:hosts:d:jobs"});
    ASSERT_TRUE(job.starts_with("maf-signed-1 ")) << job;
    job.pop_back();  // redis-cli's newline
    child_process d(lab_.exec("b", host_command("d")));
    push_job("d", job);
    ASSERT_TRUE(eventually([&] { return children_of(d.pid()).size() == 1U; }, 20s)) << host_log("d");
    push_job("d", job);
    ASSERT_TRUE(eventually([&] { return refusals("d") == 1U; }, 10s)) << host_log("d");
    EXPECT_NE(host_log("d").find("was taken already (a replay)"), std::string::npos) << host_log("d");
    EXPECT_EQ(children_of(d.pid()).size(), 1U) << "the replay started no process";
    p->signal(SIGINT);
    const int status = p->wait(30s);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << p->err();
    push_job("d", job);
    ASSERT_TRUE(eventually([&] { return refusals("d") == 2U; }, 10s)) << host_log("d");
    EXPECT_NE(host_log("d").find("the run is not live"), std::string::npos) << host_log("d");
    EXPECT_TRUE(eventually([&] { return children_of(d.pid()).empty(); }, 10s));
}

TEST_F(hosts, forged_announcements_get_no_shard_and_no_file) {
    // The probe's heartbeat key escapes the run directory; "fake" has a heartbeat no key signed.
    const auto escaped = dir_.path() / "x";
    redis({"SET", "maf:hosts:../../../../../../../../.." + escaped.string(), "attacker's text", "PX", "60000"});
    redis({"SET", "maf:hosts:fake", "{\"pid\": 1}", "PX", "60000"});
    json config = across_hosts(40);
    config["agents"][0]["hosts"] = "*";
    auto p = root(config, {"--duration", std::to_string(2 * time_scale())});
    const int status = p->wait(60s);
    ASSERT_TRUE(WIFEXITED(status));
    ASSERT_EQ(WEXITSTATUS(status), 0) << p->err();
    EXPECT_FALSE(std::filesystem::exists(escaped.string() + ".log"));
    EXPECT_EQ(p->err().find("host fake runs"), std::string::npos) << p->err();
    EXPECT_NE(p->err().find("ignoring the host announced as \"fake\": its heartbeat is not signed"), std::string::npos)
        << p->err();
    EXPECT_NE(p->err().find("that is not a host's name"), std::string::npos) << p->err();
    EXPECT_EQ(drones_in(out()).size(), 40U) << "every shard ran on b and c";
    std::set<std::string> logs;
    for (const auto& entry : std::filesystem::directory_iterator(out() / "hosts")) {
        logs.insert(entry.path().filename().string());
    }
    EXPECT_EQ(logs, (std::set<std::string>{"b.log", "c.log"}));
}

}  // namespace
}  // namespace maf::test
