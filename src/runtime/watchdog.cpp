#include "watchdog.hpp"

#include <atomic>
#include <cstdlib>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common.hpp"

namespace maf {

std::vector<std::string> steps_under_way(const std::vector<task*>& tasks) {
    std::vector<std::string> names;
    for (task* t : tasks) {
        if (std::atomic_ref<bool>(t->in_step).load(std::memory_order_acquire)) {
            names.push_back(t->ctx->name());
        }
    }
    return names;
}

stop_watchdog::stop_watchdog(run_control& control, const run_options& options, std::chrono::duration<double> grace,
                             const std::vector<task*>& tasks, std::function<void()> last_words)
    : control_(control), options_(options), grace_(grace), tasks_(tasks), last_words_(std::move(last_words)) {
    thread_ = std::thread([this] { watch(); });
}

stop_watchdog::~stop_watchdog() {
    stand_down();
    thread_.join();
}

void stop_watchdog::stand_down() {
    {
        const std::lock_guard lock(mutex_);
        done_ = true;
    }
    wake_.notify_all();
}

void stop_watchdog::watch() {
    std::optional<std::chrono::steady_clock::time_point> deadline;
    std::unique_lock lock(mutex_);
    while (!done_) {
        wake_.wait_for(lock, std::chrono::milliseconds(50));
        if (done_) {
            return;
        }
        if (!deadline && (stopped_by_signal(control_, options_) || control_.stopping())) {
            deadline = std::chrono::steady_clock::now() +
                       std::chrono::duration_cast<std::chrono::steady_clock::duration>(grace_);
        }
        if (deadline && std::chrono::steady_clock::now() >= *deadline) {
            if (auto stuck = steps_under_way(tasks_); !stuck.empty()) {
                end_the_process(stuck);  // with the lock held: stand_down() cannot return, so the run cannot go on
            }
        }
    }
}

void stop_watchdog::end_the_process(const std::vector<std::string>& stuck) {
    control_.fail(stuck.front(),
                  fmt::format("its step has not returned {:g} s (run.grace_s) after the stop ({}); the run ends "
                              "without it{}",
                              grace_.count(), control_.reason(),
                              stuck.size() > 1 ? fmt::format(" (nor the steps of {})",
                                                             fmt::join(stuck.begin() + 1, stuck.end(), ", "))
                                               : std::string()));
    last_words_();
    std::_Exit(exit_failure);  // the stuck thread uses what an orderly exit would destroy
}

}  // namespace maf
