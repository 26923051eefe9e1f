#include "runtime/scheduler.hpp"

#include <algorithm>

#include <fmt/format.h>

namespace maf {

using std::chrono::nanoseconds;

deadline_step advance_deadline(nanoseconds deadline, nanoseconds period, nanoseconds finished) noexcept {
    nanoseconds next = deadline + period;
    if (finished <= next) {
        return {next, 0};
    }
    const auto behind = (finished - next + period - nanoseconds(1)) / period;
    return {next + behind * period, static_cast<std::uint64_t>(behind)};
}

void run_control::request_stop(std::string reason) {
    const std::lock_guard lock(mutex_);
    if (reason_.empty()) {
        reason_ = std::move(reason);
    }
    stop_.store(true, std::memory_order_release);
}

void run_control::fail(std::string component, std::string message) {
    {
        const std::lock_guard lock(mutex_);
        if (!failed_) {
            failed_ = true;
            reason_ = fmt::format("{} failed: {}", component, message);
        }
    }
    request_stop("");
}

bool run_control::failed() const {
    const std::lock_guard lock(mutex_);
    return failed_;
}

std::string run_control::reason() const {
    const std::lock_guard lock(mutex_);
    return reason_;
}

bool run_step(task& t, run_control& control, const tick& now) {
    try {
        t.target->step(*t.ctx, now);
        return true;
    } catch (const std::exception& e) {
        control.fail(t.ctx->name(), e.what());
    } catch (...) {
        control.fail(t.ctx->name(), "an exception that is not a std::exception");
    }
    return false;
}

namespace {

bool later(const task* a, const task* b) {
    return a->next > b->next;
}

}  // namespace

realtime_scheduler::realtime_scheduler(std::vector<task*> tasks, unsigned threads, run_control& control,
                                       std::chrono::steady_clock::time_point start)
    : queue_(std::move(tasks)), control_(control), start_(start) {
    std::make_heap(queue_.begin(), queue_.end(), later);
    const auto n = std::max(1U, std::min<unsigned>(threads, static_cast<unsigned>(queue_.size())));
    for (unsigned i = 0; i < n; ++i) {
        threads_.emplace_back([this] { work(); });
    }
}

realtime_scheduler::~realtime_scheduler() {
    stop();
}

void realtime_scheduler::stop() {
    {
        const std::lock_guard lock(mutex_);
        stopping_ = true;
    }
    wake_.notify_all();
    for (auto& t : threads_) {
        if (t.joinable()) {
            t.join();
        }
    }
}

void realtime_scheduler::work() {
    std::unique_lock lock(mutex_);
    while (!stopping_ && !control_.stopping()) {
        if (queue_.empty()) {
            wake_.wait(lock);
            continue;
        }
        task* t = queue_.front();
        const auto due = start_ + t->next;
        if (std::chrono::steady_clock::now() < due) {
            // Wake at least every 50 ms so that a stop is seen even while no step is due.
            wake_.wait_until(lock, std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
            continue;
        }
        std::pop_heap(queue_.begin(), queue_.end(), later);
        queue_.pop_back();
        lock.unlock();

        const auto began = std::chrono::steady_clock::now();
        const bool ok = run_step(*t, control_, tick{t->next, t->steps});
        const auto ended = std::chrono::steady_clock::now();
        t->longest_step = std::max(t->longest_step, nanoseconds(ended - began));
        ++t->steps;
        const auto step = advance_deadline(t->next, t->period, nanoseconds(ended - start_));
        t->overruns += step.skipped > 0 ? 1 : 0;
        control_.count_step(step.skipped > 0);
        t->skipped += step.skipped;
        t->next = step.next;

        lock.lock();
        if (ok) {
            queue_.push_back(t);
            std::push_heap(queue_.begin(), queue_.end(), later);
        }
        wake_.notify_one();
    }
}

/// A fork-join pool for the tasks of one virtual tick.
class batch_pool {
public:
    explicit batch_pool(unsigned threads) {
        for (unsigned i = 1; i < threads; ++i) {
            threads_.emplace_back([this] { work(); });
        }
    }
    batch_pool(const batch_pool&) = delete;
    batch_pool& operator=(const batch_pool&) = delete;
    ~batch_pool() {
        {
            const std::lock_guard lock(mutex_);
            quit_ = true;
        }
        start_.notify_all();
        for (auto& t : threads_) {
            t.join();
        }
    }

    /// Calls `fn(i)` for every i < n, on all threads including the caller's; returns when all are done.
    void run(std::size_t n, const std::function<void(std::size_t)>& fn) {
        if (threads_.empty() || n < 2) {
            for (std::size_t i = 0; i < n; ++i) {
                fn(i);
            }
            return;
        }
        {
            const std::lock_guard lock(mutex_);
            fn_ = &fn;
            n_ = n;
            next_.store(0);
            busy_ = threads_.size();
            ++generation_;
        }
        start_.notify_all();
        drain();
        std::unique_lock lock(mutex_);
        done_.wait(lock, [this] { return busy_ == 0; });
    }

private:
    void drain() {
        constexpr std::size_t chunk = 64;  // tasks taken at a time: few atomic operations for big swarms
        for (std::size_t i = next_.fetch_add(chunk); i < n_; i = next_.fetch_add(chunk)) {
            for (std::size_t j = i; j < std::min(i + chunk, n_); ++j) {
                (*fn_)(j);
            }
        }
    }
    void work() {
        std::uint64_t seen = 0;
        std::unique_lock lock(mutex_);
        for (;;) {
            start_.wait(lock, [&] { return quit_ || generation_ != seen; });
            if (quit_) {
                return;
            }
            seen = generation_;
            lock.unlock();
            drain();
            lock.lock();
            if (--busy_ == 0) {
                done_.notify_one();
            }
        }
    }

    std::vector<std::thread> threads_;
    std::mutex mutex_;
    std::condition_variable start_;
    std::condition_variable done_;
    const std::function<void(std::size_t)>* fn_ = nullptr;
    std::size_t n_ = 0;
    std::atomic<std::size_t> next_{0};
    std::size_t busy_ = 0;
    std::uint64_t generation_ = 0;
    bool quit_ = false;
};

virtual_clock::virtual_clock(std::vector<task*> tasks, unsigned threads, run_control& control, nanoseconds duration,
                             std::function<void()> commit)
    : tasks_(std::move(tasks)),
      pool_(std::make_unique<batch_pool>(std::max(1U, threads))),
      control_(control),
      duration_(duration),
      commit_(std::move(commit)) {}

virtual_clock::~virtual_clock() = default;

nanoseconds virtual_clock::next() const {
    if (tasks_.empty()) {
        return duration_;
    }
    return (*std::min_element(tasks_.begin(), tasks_.end(), [](auto* a, auto* b) { return a->next < b->next; }))->next;
}

bool virtual_clock::advance() {
    if (control_.stopping() || tasks_.empty()) {
        return false;
    }
    const nanoseconds now = next();
    if (now >= duration_) {
        control_.request_stop("duration reached");
        return false;
    }
    now_ = now;
    due_.clear();
    for (task* t : tasks_) {
        if (t->next == now) {
            due_.push_back(t);
        }
    }
    pool_->run(due_.size(), [&](std::size_t i) { run_step(*due_[i], control_, tick{now, due_[i]->steps}); });
    commit_();
    for (task* t : due_) {
        ++t->steps;
        t->next += t->period;
    }
    return true;
}

void run_virtual(std::vector<task*> tasks, unsigned threads, run_control& control, nanoseconds duration,
                 const std::function<void()>& commit, const std::function<bool()>& interrupted) {
    virtual_clock clock(std::move(tasks), threads, control, duration, commit);
    while (!interrupted() && clock.advance()) {
    }
}

}  // namespace maf
