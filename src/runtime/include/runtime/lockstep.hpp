#pragma once
// An experiment stepped by its caller one tick at a time: what training loops and environments for
// reinforcement learning drive (maf train, maf.ParallelEnv).

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "runtime/experiment.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

class local_components;

struct lockstep_options {
    std::filesystem::path run_dir;        ///< where components write their records; created if missing
    std::shared_ptr<spdlog::logger> log;  ///< the components' log; none: warnings and errors to stderr
    shared_values* shared = nullptr;      ///< values kept across runs (the perception's tables); none: the run's own
    std::function<void(run_services&)> prepare;  ///< called before any `init`: services the caller provides
    /// Real time: each tick waits until its time has come on the wall clock (counted from the first tick),
    /// for drones that fly for real. Otherwise ticks follow each other at once.
    bool paced = false;
};

/// The Thread components of an experiment, in this process, under the virtual clock, stepped by `step()`.
/// Its ticks are those of `maf run --clock virtual`: the same components, seeds and order, so a lock-step run
/// records what that run records (paced or not). Process workers are refused (config_error): they keep their
/// own time.
class lockstep_run {
public:
    /// Builds and initialises every component; a failing `init` throws std::runtime_error naming it, and a
    /// communicator that cannot open throws communicator_error.
    lockstep_run(const experiment& ex, const registry& reg, const lockstep_options& options);
    lockstep_run(const lockstep_run&) = delete;
    lockstep_run& operator=(const lockstep_run&) = delete;
    /// Shuts the components down if `finish` was not called (errors are logged, not thrown).
    ~lockstep_run();

    /// One tick: every component due at the next time steps, then their publishes become visible. False,
    /// with nothing stepped, once the experiment's duration is reached or a component asked to stop. A
    /// component that throws fails the run: std::runtime_error naming it.
    [[nodiscard]] bool step();
    /// The time of the last tick.
    [[nodiscard]] std::chrono::nanoseconds now() const noexcept { return clock_->now(); }
    /// Paced runs: ticks that began later than their time on the wall clock (the caller was slow, or the
    /// steps were).
    [[nodiscard]] std::size_t late_ticks() const noexcept { return late_; }
    /// The experiment's first communicator, where its components publish.
    [[nodiscard]] communicator& comm() const noexcept { return *comms_.front(); }
    [[nodiscard]] run_services& services() noexcept;
    /// Why the run stopped, once it has.
    [[nodiscard]] std::string reason() const { return control_.reason(); }
    /// Shuts every component down (records flushed); throws std::runtime_error if a shutdown failed.
    void finish();

private:
    void shut_down();
    std::shared_ptr<spdlog::logger> log_;
    run_control control_;
    std::vector<std::unique_ptr<communicator>> comms_;
    std::unique_ptr<local_components> locals_;
    std::unique_ptr<virtual_clock> clock_;
    bool paced_;
    std::optional<std::chrono::steady_clock::time_point> start_;  // paced: the wall time of tick 0
    std::size_t late_ = 0;
    bool finished_ = false;
};

}  // namespace maf
