#pragma once
// The components one process hosts: the root's Thread workers, or a worker process's share of a run.

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string_view>
#include <vector>

#include <spdlog/logger.h>

#include "runtime/cohort.hpp"
#include "runtime/experiment.hpp"
#include "runtime/scheduler.hpp"
#include "status.hpp"

namespace maf {

/// Builds the components of `specs` with their contexts, and steps them as one process does: in real time,
/// the components of one period and communicator as a cohort that publishes in one batch and reads each
/// channel once per step; under the virtual clock, through the run's staged communicators, reading each
/// channel once per tick.
class local_components {
public:
    struct settings {
        const experiment* ex = nullptr;
        const registry* reg = nullptr;
        std::vector<const component_spec*> specs;
        std::vector<communicator*> comms;  ///< by communicator index; only those the specs use need be set
        bool virtual_clock = false;
        std::filesystem::path dir;
        std::shared_ptr<spdlog::logger> log;
        run_control* control = nullptr;
        std::function<void(std::string_view)> request_stop;  ///< what a component's ctx.request_stop does
    };
    explicit local_components(const settings& s);
    local_components(const local_components&) = delete;
    local_components& operator=(const local_components&) = delete;
    ~local_components();

    /// In config order; the first failure fails the run and stops the rest from starting.
    void init();
    /// The components whose init succeeded.
    [[nodiscard]] const std::vector<task*>& tasks() const noexcept { return tasks_; }
    /// In real time: their cohorts, with what they published in init made visible.
    [[nodiscard]] std::vector<cohort> realtime_cohorts();
    /// Under the virtual clock, after a commit: the next reads fetch what the tick published.
    void invalidate_reads() noexcept;
    /// Shuts down the components whose init succeeded; a failure fails the run.
    void shutdown();
    [[nodiscard]] std::vector<component_stats> stats() const;

private:
    struct local;
    run_control& control_;
    shared_values values_;
    run_services services_;
    std::map<std::pair<std::chrono::nanoseconds, std::size_t>, std::unique_ptr<cohort_publisher>> cohorts_;
    std::map<std::size_t, std::unique_ptr<read_cache>> caches_;  // virtual clock: by communicator index
    std::vector<std::unique_ptr<local>> locals_;
    std::vector<task*> tasks_;
};

/// Runs `locals` under the virtual clock until the duration, a stop, or `interrupted()` (checked before each
/// tick). With `barrier`, in lock step with the run's other processes: every process ticks whenever any
/// component of the experiment is due, and each tick is stepped everywhere, then committed everywhere, then
/// read, so the records are those of the same run in one process. A wait for a missing process ends when
/// `keep_waiting()` says no or the barrier is abandoned; then this process stops too.
void run_virtual_clock(const experiment& ex, local_components& locals, const std::vector<communicator*>& comms,
                       tick_barrier* barrier, run_control& control, const std::function<bool()>& interrupted,
                       const std::function<bool()>& keep_waiting);

}  // namespace maf
