#pragma once
// The root's side of Process workers: starting them and watching them die.

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "runtime/experiment.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

/// "was killed by signal 9 (Killed)", "exited with status 1": a wait status for messages.
[[nodiscard]] std::string describe_exit(int status);

/// Starts the worker processes of a run and watches them: a child that dies is restarted (when its entry
/// asks for it) or fails the run, reported with the components it hosts, its pid and signal. Never leaves a
/// child behind: the destructor kills what still runs.
class supervisor {
public:
    /// Workers run `executable worker --run-dir DIR --run-id ID --log-level LEVEL --process NAME`.
    supervisor(const std::filesystem::path& executable, const std::filesystem::path& run_dir, const std::string& run_id,
               const std::string& log_level, spdlog::logger& log, run_control& control);
    supervisor(const supervisor&) = delete;
    supervisor& operator=(const supervisor&) = delete;
    ~supervisor();

    void start(const process_spec& spec);
    /// During the run: handles children that ended.
    void poll();
    /// After the stop signal: sends every child SIGTERM (a worker stops on it as on the stop signal), waits up to
    /// `grace` for each to exit, then kills the rest.
    void stop(std::chrono::duration<double> grace);

private:
    struct child {
        const process_spec* spec;
        pid_t pid = -1;
        unsigned restarts = 0;
    };
    void launch(child& c);
    void fail(const child& c, pid_t pid, int status);

    std::vector<std::string> worker_args_;
    spdlog::logger& log_;
    run_control& control_;
    std::vector<child> children_;
};

}  // namespace maf
