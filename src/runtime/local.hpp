#pragma once
// The components one process hosts: the root's Thread workers, or a worker process's share of a run.

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include <spdlog/logger.h>

#include "runtime/cohort.hpp"
#include "runtime/experiment.hpp"
#include "runtime/scheduler.hpp"
#include "status.hpp"

namespace maf {

/// Builds the components of `specs` with their contexts, and steps them as one process does. Their publishes
/// are staged here, never in a communicator: in real time the components of one period and communicator are a
/// cohort that publishes in one batch when its step ends; under the virtual clock the components of one
/// communicator publish in one batch at `commit()`, when the tick ends. On a communicator that crosses
/// processes they read each channel once per step (per tick).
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
        shared_values* shared = nullptr;                     ///< values kept across runs; none: the run's own
        std::function<void(run_services&)> prepare;          ///< called before any `init`: the caller's services
    };
    explicit local_components(const settings& s);
    local_components(const local_components&) = delete;
    local_components& operator=(const local_components&) = delete;
    ~local_components();

    /// In config order; the first failure fails the run and stops the rest from starting.
    void init();
    /// What the clock steps once every init succeeded: a task per component, or per range of a block
    /// (docs/kernel.md).
    [[nodiscard]] const std::vector<task*>& tasks() const noexcept { return tasks_; }
    /// How many components it hosts.
    [[nodiscard]] std::size_t size() const noexcept { return locals_.size(); }
    /// In real time: their cohorts, with what they published in init made visible.
    [[nodiscard]] std::vector<cohort> realtime_cohorts();
    /// Under the virtual clock, at the end of a tick: publishes what the components published since the last
    /// commit, one batch per communicator. Throws communicator_error.
    void commit();
    /// Under the virtual clock, once every process has committed: the next reads fetch what the tick published.
    void invalidate_reads() noexcept;
    /// Shuts down the components whose init succeeded; a failure fails the run.
    void shutdown();
    [[nodiscard]] std::vector<component_stats> stats() const;
    [[nodiscard]] run_services& services() noexcept { return services_; }

private:
    struct local;
    struct range;
    class block_range;
    /// Puts the copies that a block_steppable first copy `joins` into ranges of its block.
    void make_blocks(const settings& s);
    /// The ranges of the block of locals [first, end).
    void make_ranges(const settings& s, block_steppable& block, std::size_t first, std::size_t end);
    run_control& control_;
    std::optional<shared_values> own_values_;
    shared_values& values_;
    run_services services_;
    /// By (period, communicator index); under the virtual clock the period is 0: one cohort per communicator.
    std::map<std::pair<std::chrono::nanoseconds, std::size_t>, std::unique_ptr<cohort_publisher>> cohorts_;
    std::vector<std::unique_ptr<local>> locals_;
    std::vector<std::unique_ptr<range>> ranges_;
    std::size_t initialised_ = 0;  ///< the first locals, whose init succeeded
    std::vector<task*> tasks_;
    std::vector<cohort_publisher*> task_cohorts_;  ///< each task's
};

/// What ends a tick under the virtual clock: with `barrier`, every process has stepped it, then each commits,
/// then every process has committed; then the next reads fetch again. So the records are those of the same run
/// in one process. A failure fails the run; a wait for a missing process ends when `keep_waiting()` says no or
/// the barrier is abandoned, and then this process stops too.
[[nodiscard]] std::function<void()> tick_commit(local_components& locals, tick_barrier* barrier, run_control& control,
                                                std::function<bool()> keep_waiting);

/// Runs `locals` under the virtual clock until the duration, a stop, or `interrupted()` (checked before each
/// tick). With `barrier`, in lock step with the run's other processes: every process ticks whenever any
/// component of the experiment is due, and each tick ends with `tick_commit`. With a `speed`, paced (the
/// root's: the other processes keep its pace through the barrier).
void run_virtual_clock(const experiment& ex, local_components& locals, tick_barrier* barrier, run_control& control,
                       const std::function<bool()>& interrupted, const std::function<bool()>& keep_waiting,
                       std::optional<double> speed = std::nullopt);

}  // namespace maf
