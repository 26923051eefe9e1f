#include "liveness.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace maf {

namespace {
constexpr auto beat_every = std::chrono::seconds(1);
constexpr auto beat_ttl = std::chrono::seconds(2);
constexpr std::string_view prefix = "alive:";
}  // namespace

std::string heartbeat_key_of(const std::string& process) {
    return fmt::format("{}{}", prefix, process);
}

worker_heartbeat::worker_heartbeat(communicator& comm, const std::string& process, spdlog::logger& log)
    : meet_(comm.make_rendezvous(rendezvous_scope::run)), key_(heartbeat_key_of(process)), log_(log) {
    if (meet_) {
        thread_ = std::thread([this] { beat(); });
    }
}

worker_heartbeat::~worker_heartbeat() {
    {
        const std::lock_guard lock(mutex_);
        done_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) {
        thread_.join();
    }
}

void worker_heartbeat::beat() {
    std::unique_lock lock(mutex_);
    while (!done_) {
        lock.unlock();
        try {
            meet_->put(key_, "1", beat_ttl);
        } catch (const communicator_error& e) {
            log_.debug("heartbeat: {}", e.what());  // the run's own reads and writes report a lost server
        }
        lock.lock();
        wake_.wait_for(lock, beat_every, [this] { return done_; });
    }
}

worker_liveness::worker_liveness(const experiment& ex, const std::vector<communicator*>& comms, run_control& control)
    : ex_(ex), control_(control) {
    std::map<std::size_t, std::vector<const process_spec*>> by_communicator;
    for (const auto& p : ex.processes) {
        by_communicator[p.components.front()->communicator].push_back(&p);
    }
    for (auto& [index, processes] : by_communicator) {
        if (auto meet = comms.at(index)->make_rendezvous(rendezvous_scope::run)) {
            watched_.push_back({std::move(meet), std::move(processes)});
        }
    }
}

void worker_liveness::poll() {
    const auto now = std::chrono::steady_clock::now();
    if (watched_.empty() || now < next_ || control_.stopping()) {
        return;
    }
    next_ = now + beat_every;
    for (auto& w : watched_) {
        std::vector<std::string> alive;
        try {
            alive = w.meet->keys_with(prefix);
        } catch (const communicator_error&) {
            continue;  // the run's own reads and writes report a lost server, with what to do
        }
        std::sort(alive.begin(), alive.end());
        for (const process_spec* p : w.processes) {
            const auto last = last_seen_.find(p->name);
            if (std::binary_search(alive.begin(), alive.end(), p->name)) {
                last_seen_[p->name] = now;
            } else if (last != last_seen_.end() &&
                       now - last->second >= std::chrono::duration<double>(ex_.run.worker_timeout_s)) {
                control_.fail(p->describe(),
                              fmt::format("its process has not been heard from for {:g} s (run.worker_timeout_s): it "
                                          "is stopped (SIGSTOP, a debugger) or its machine is cut off, and the run "
                                          "cannot go on without it",
                                          ex_.run.worker_timeout_s));
                return;
            }
        }
    }
}

}  // namespace maf
