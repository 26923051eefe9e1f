#pragma once
// Whether the worker processes of a run are still running: a heartbeat each, through the run's rendezvous.

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <spdlog/logger.h>

#include "maf/communicator.hpp"
#include "runtime/experiment.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

/// A worker process's heartbeat: the key `alive:PROCESS` of the run's rendezvous, put once a second by a thread
/// of its own with a time to live of 2 s, so that it is gone soon after its process (the run leaves no keys
/// behind). A worker that is stopped (SIGSTOP, a debugger) or cut off lets it expire; a step that takes long
/// does not. A failed put is tried again at the next beat.
class worker_heartbeat {
public:
    worker_heartbeat(communicator& comm, const std::string& process, spdlog::logger& log);
    worker_heartbeat(const worker_heartbeat&) = delete;
    worker_heartbeat& operator=(const worker_heartbeat&) = delete;
    ~worker_heartbeat();

private:
    void beat();

    std::unique_ptr<rendezvous> meet_;
    std::string key_;
    spdlog::logger& log_;
    std::mutex mutex_;
    std::condition_variable wake_;
    bool done_ = false;
    std::thread thread_;
};

/// The root's side: fails the run when a worker process whose heartbeat it has seen has been missing for
/// `run.worker_timeout_s` since it was last seen, naming it. Under the virtual clock every process would wait for it at
/// the tick barrier for ever; in real time its drones would freeze where they are. Processes on a communicator without
/// a rendezvous are not watched.
class worker_liveness {
public:
    worker_liveness(const experiment& ex, const std::vector<communicator*>& comms, run_control& control);
    /// At most once a second (a round trip per communicator); call it while the run goes.
    void poll();

private:
    struct watched {
        std::unique_ptr<rendezvous> meet;
        std::vector<const process_spec*> processes;
    };
    const experiment& ex_;
    run_control& control_;
    std::vector<watched> watched_;
    std::map<std::string, std::chrono::steady_clock::time_point> last_seen_;
    std::chrono::steady_clock::time_point next_{};
};

/// The heartbeat's key of a worker process.
[[nodiscard]] std::string heartbeat_key_of(const std::string& process);

}  // namespace maf
