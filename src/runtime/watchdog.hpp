#pragma once
// The last resort of a stop: a step that never returns holds a thread that nothing can stop.

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "runtime/runtime.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

/// Ends the process when a step is still running `grace` after the run's stop (a signal, the duration, a
/// failure). A step that never returns (a Python controller that sleeps, a model that loops) holds a thread that
/// no one can stop; without this the run would outlive every signal but SIGKILL. At the deadline it fails the
/// run naming the components whose step is still running, calls `last_words` (the summary, the log) and exits
/// the process with status 1. Shutdowns are left the time they take: they write the records. It also sees the
/// stop signals itself, since a stuck step keeps the clock from looking.
class stop_watchdog {
public:
    stop_watchdog(run_control& control, const run_options& options, std::chrono::duration<double> grace,
                  const std::vector<task*>& tasks, std::function<void()> last_words);
    stop_watchdog(const stop_watchdog&) = delete;
    stop_watchdog& operator=(const stop_watchdog&) = delete;
    ~stop_watchdog();  ///< stands down

    /// Every step has ended and the components are shut down: from now on it does nothing.
    void stand_down();

private:
    void watch();
    [[noreturn]] void end_the_process(const std::vector<std::string>& stuck);

    run_control& control_;
    const run_options& options_;
    std::chrono::duration<double> grace_;
    const std::vector<task*>& tasks_;
    std::function<void()> last_words_;
    std::mutex mutex_;
    std::condition_variable wake_;
    bool done_ = false;
    std::thread thread_;
};

/// The components among `tasks` whose step is running now, by name.
[[nodiscard]] std::vector<std::string> steps_under_way(const std::vector<task*>& tasks);

}  // namespace maf
