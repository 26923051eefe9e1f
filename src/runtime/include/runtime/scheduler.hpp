#pragma once
// Steps components at their periods: drift-free in real time, or as fast as possible in virtual time.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "maf/component.hpp"

namespace maf {

/// One component as the scheduler sees it, with its counters.
struct task {
    component* target = nullptr;
    context* ctx = nullptr;
    std::chrono::nanoseconds period{};
    std::chrono::nanoseconds next{};  ///< when its next step is due, from the start of the run
    std::uint64_t steps = 0;
    std::uint64_t overruns = 0;  ///< steps that ended after the next one was due
    std::uint64_t skipped = 0;   ///< periods dropped to catch up after overruns
    std::chrono::nanoseconds longest_step{};
    std::size_t components = 1;  ///< how many it steps: a block's range steps several (docs/kernel.md)
    bool in_step = false;        ///< while its step runs (through std::atomic_ref): what the stop's watchdog names
};

/// Where the next deadline of a fixed-rate task falls: `deadline + period`, or, when the step that was
/// due at `deadline` ended at `finished` after that, the first multiple of the period after `finished`
/// (the ticks in between are skipped, never run late in a burst). Never `finished + period`: no drift.
struct deadline_step {
    std::chrono::nanoseconds next;
    std::uint64_t skipped;
};
[[nodiscard]] deadline_step advance_deadline(std::chrono::nanoseconds deadline, std::chrono::nanoseconds period,
                                             std::chrono::nanoseconds finished) noexcept;

/// Shared by every thread of a run: the stop flag and the first failure.
class run_control {
public:
    void request_stop(std::string reason);
    void fail(std::string component, std::string message);
    /// An emergency stop (SIGQUIT, the viewer's stop button): what `on_emergency` set runs first, then the run
    /// fails with "emergency stop (`why`)". Only the first counts.
    void emergency(const std::string& why);
    /// What an emergency does first in this process (the components' emergency_stop); empty: nothing.
    void on_emergency(std::function<void(const std::string&)> first);
    [[nodiscard]] bool emergency_stopped() const;
    [[nodiscard]] bool stopping() const noexcept { return stop_.load(std::memory_order_acquire); }
    [[nodiscard]] bool failed() const;
    /// Why the run stopped ("duration reached", "agents[0] (...) failed: ...").
    [[nodiscard]] std::string reason() const;

    /// Run-wide counts of the real-time clock's steps, readable while the run goes (for its status).
    void count_steps(std::uint64_t n, bool overrun) noexcept {
        steps_.fetch_add(n, std::memory_order_relaxed);
        if (overrun) {
            overruns_.fetch_add(n, std::memory_order_relaxed);
        }
    }
    [[nodiscard]] std::uint64_t steps() const noexcept { return steps_.load(std::memory_order_relaxed); }
    [[nodiscard]] std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }

private:
    std::atomic<std::uint64_t> steps_{0};
    std::atomic<std::uint64_t> overruns_{0};
    std::atomic<bool> stop_{false};
    mutable std::mutex mutex_;
    std::string reason_;
    bool failed_ = false;
    bool emergency_ = false;
    std::function<void(const std::string&)> on_emergency_;
};

/// Runs `t`'s step, turning an exception into a run failure. Returns false when it failed.
bool run_step(task& t, run_control& control, const tick& now);

/// Tasks that step together in real time, the way the virtual clock steps a tick: at each deadline every
/// member steps, in parallel on the pool, then `commit` makes their publishes visible together, then the
/// deadline advances by the period (an overrun skips the periods it missed). Every member has the same
/// period. A cohort of one task is a task on its own.
struct cohort {
    std::vector<task*> members;
    std::function<void()> commit;  ///< may be empty; an exception from it fails the run
    std::function<void()> begin;   ///< may be empty; called as each step begins, before any member steps
};

/// Fixed-rate real-time scheduling of cohorts on a small pool of threads. A cohort's deadline steps are
/// taken one at a time, and idle threads help step the members of the cohort being stepped; each member
/// steps on one thread at a time. The pool runs from the constructor until `stop()`.
class realtime_scheduler {
public:
    realtime_scheduler(std::vector<cohort> cohorts, unsigned threads, run_control& control,
                       std::chrono::steady_clock::time_point start);
    /// Each task a cohort of its own.
    realtime_scheduler(const std::vector<task*>& tasks, unsigned threads, run_control& control,
                       std::chrono::steady_clock::time_point start);
    realtime_scheduler(const realtime_scheduler&) = delete;
    realtime_scheduler& operator=(const realtime_scheduler&) = delete;
    ~realtime_scheduler();
    void stop();

private:
    struct unit;
    void work();
    /// Steps members of `u` until none is left to take; the thread that ends the last one finishes `u`.
    void help(unit& u);
    void finish(unit& u);
    std::vector<std::unique_ptr<unit>> units_;
    std::vector<unit*> queue_;   // a heap ordered by `next`, of the units not being stepped
    std::vector<unit*> active_;  // units being stepped that have members left to take
    run_control& control_;
    std::chrono::steady_clock::time_point start_;
    std::mutex mutex_;
    std::condition_variable wake_;
    std::atomic<bool> stopping_{false};
    std::vector<std::thread> threads_;
};

class batch_pool;

/// Steps tasks in simulated time, one tick per `advance`: every task due at the next time t runs (in
/// parallel on `threads`), then `commit` makes their publishes visible, then time moves to the next due
/// step. Deterministic. A task without a `target` only marks when ticks are due.
class virtual_clock {
public:
    virtual_clock(std::vector<task*> tasks, unsigned threads, run_control& control, std::chrono::nanoseconds duration,
                  std::function<void()> commit);
    virtual_clock(const virtual_clock&) = delete;
    virtual_clock& operator=(const virtual_clock&) = delete;
    ~virtual_clock();
    /// One tick. False, with nothing stepped, once the run is stopping or the next step would be at or
    /// after `duration` (then the run stops with "duration reached").
    [[nodiscard]] bool advance();
    /// The time of the last tick (0 before the first).
    [[nodiscard]] std::chrono::nanoseconds now() const noexcept { return now_; }
    /// The time of the next tick: the earliest step due (the duration when there is none).
    [[nodiscard]] std::chrono::nanoseconds next() const;

private:
    std::vector<task*> tasks_;
    std::unique_ptr<batch_pool> pool_;
    run_control& control_;
    std::chrono::nanoseconds duration_;
    std::function<void()> commit_;
    std::chrono::nanoseconds now_{};
    std::vector<task*> due_;
};

/// Runs a virtual clock until `duration`, a stop, or `interrupted()`.
/// With a `speed` (> 0), tick t runs no earlier than t / speed of wall time after the start, so that a run can be
/// watched; `interrupted` is asked at least every 50 ms meanwhile.
void run_virtual(std::vector<task*> tasks, unsigned threads, run_control& control, std::chrono::nanoseconds duration,
                 const std::function<void()>& commit, const std::function<bool()>& interrupted,
                 std::optional<double> speed = std::nullopt);

}  // namespace maf
