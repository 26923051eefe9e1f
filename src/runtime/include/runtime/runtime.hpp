#pragma once
// Runs a loaded experiment: the root process with its Thread components and supervised Process children,
// and the child side of a Process worker.

#include <algorithm>
#include <array>
#include <atomic>
#include <filesystem>
#include <string>
#include <string_view>

#include "runtime/experiment.hpp"

namespace maf {

/// Exit statuses of `maf run` (also in the README).
enum exit_status : int {
    exit_ok = 0,            ///< the run ended as asked: duration, Ctrl-C, SIGTERM or a component's request
    exit_failure = 1,       ///< a component failed, a child died, or the communicator was lost
    exit_config_error = 2,  ///< nothing was started
};

struct run_options {
    std::string log_level = "info";
    std::filesystem::path executable;          ///< this binary, re-executed for Process workers
    const std::atomic<int>* signal = nullptr;  ///< set by the SIGINT/SIGTERM handler
    std::filesystem::path* run_dir = nullptr;  ///< if given, set to the run directory once it is made
};

/// The root of a run. Creates the run directory, starts everything, stops everything, returns the exit status.
/// Throws config_error, having made nothing, when `options.log_level` is not one of `log_levels`.
[[nodiscard]] int run_root(const experiment& ex, const registry& reg, const run_options& options);

/// The child side of a Process worker: runs the worker process `process_name` (process_spec::name) of the run
/// in `run_dir`, with the classes of `reg` (the same the root had: the composition root fills both).
[[nodiscard]] int run_child(const std::filesystem::path& run_dir, const std::string& process_name,
                            const std::string& run_id, registry& reg, const run_options& options);

/// The levels of `--log-level` (spdlog's).
inline constexpr std::array<std::string_view, 7> log_levels{"trace", "debug",    "info", "warn",
                                                            "error", "critical", "off"};
[[nodiscard]] constexpr bool is_log_level(std::string_view level) noexcept {
    return std::find(log_levels.begin(), log_levels.end(), level) != log_levels.end();
}

/// `maf host`: a machine that joins runs through a Redis server and hosts the worker processes they place on it.
struct host_options {
    /// The communicator it meets roots through (as an experiment's `communicators` entry gives one): its
    /// rendezvous, and for each run it joins, the run's stop signal.
    communicator_spec meet;
    std::string name;                        ///< how experiments name it (`"hosts"`)
    std::filesystem::path dir = "maf-host";  ///< where the runs' directories are made on this machine
    /// The key the roots sign their jobs with (docs/security.md): from this file, else this environment variable.
    std::filesystem::path job_key_file;
    std::string job_key_env = "MAF_JOB_KEY";
    std::string log_level = "info";
    std::filesystem::path executable;          ///< this binary, for the worker processes
    const std::atomic<int>* signal = nullptr;  ///< set by the SIGINT/SIGTERM handler
};

/// Joins runs until SIGINT or SIGTERM: heartbeats, takes jobs, starts and supervises their worker processes,
/// forwards their logs and reports their end. Returns the exit status.
[[nodiscard]] int run_host(const host_options& options, registry& reg);

/// `runs/<name>/<timestamp>` (or `run.out` exactly), created; a second run in the same second gets a suffix.
[[nodiscard]] std::filesystem::path make_run_dir(const run_settings& run);

}  // namespace maf
