#pragma once
// Hosts: `maf host` on each machine joins runs through Redis and runs the worker processes the root sends it;
// the root supervises them by heartbeat. Keys and messages: docs/distributed.md, "Several machines".

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"
#include "runtime/scheduler.hpp"
#include "signing.hpp"

namespace maf {

/// The root's side: waits for the hosts an experiment places processes on, sends each its part of the run,
/// and watches them: a host whose heartbeat stops for 2 s, or that reports a dead process, fails the run (or,
/// when every process it had may restart, they start again on another host). Each host's log is copied into
/// `<run dir>/hosts/<name>.log`.
class remote_hosts {
public:
    /// `comms`: the run's communicators, by index; the hosts meet on the rendezvous of their processes' communicator.
    remote_hosts(const experiment& ex, const std::vector<communicator*>& comms, std::string run_id,
                 std::filesystem::path run_dir, spdlog::logger& log, run_control& control);
    remote_hosts(const remote_hosts&) = delete;
    remote_hosts& operator=(const remote_hosts&) = delete;
    ~remote_hosts();

    /// Waits up to run.host_timeout_s for the hosts, places the processes for any host ("*") over those that
    /// joined, and sends each host its processes. Throws std::runtime_error naming the hosts that are missing.
    void start(const std::string& log_level);
    /// During the run: the root's heartbeat, the hosts' heartbeats, their reports and logs.
    void poll();
    /// After the stop signal: waits up to `grace` (and 2 s more) for every host to report its processes ended.
    void stop(std::chrono::duration<double> grace);

private:
    struct host {
        std::string name;
        std::vector<const process_spec*> processes;
        bool done = false;
        bool silent = false;
        std::ofstream log;
    };
    void send(host& h);
    void collect_logs();
    void handle_events();
    void check_heartbeats();
    [[nodiscard]] host& host_named(const std::string& name);
    /// Whether host `name` has a heartbeat signed with the job key (a name that is not plain never has).
    [[nodiscard]] bool announced(const std::string& name);

    const experiment& ex_;
    std::optional<job_key> key_;     ///< signs the jobs, checks the hosts' heartbeats
    std::set<std::string> refused_;  ///< announcements already warned about
    std::string run_id_;
    std::filesystem::path dir_;
    spdlog::logger& log_;
    run_control& control_;
    std::string log_level_;
    std::unique_ptr<rendezvous> hosts_meet_;  ///< where hosts announce themselves and take jobs
    std::unique_ptr<rendezvous> run_meet_;    ///< this run's heartbeat, the hosts' reports and logs
    std::map<std::string, host> hosts_;
    std::map<const process_spec*, unsigned> restarts_;
    std::chrono::steady_clock::time_point next_poll_{};
};

}  // namespace maf
