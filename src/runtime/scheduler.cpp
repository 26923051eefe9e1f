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

void run_control::emergency(const std::string& why) {
    std::function<void(const std::string&)> first;
    {
        const std::lock_guard lock(mutex_);
        if (emergency_) {
            return;
        }
        emergency_ = true;
        first = on_emergency_;
    }
    if (first) {
        first(why);
    }
    {
        const std::lock_guard lock(mutex_);
        if (!failed_) {
            failed_ = true;
            reason_ = fmt::format("emergency stop ({})", why);
        }
    }
    request_stop("");
}

void run_control::on_emergency(std::function<void(const std::string&)> first) {
    const std::lock_guard lock(mutex_);
    on_emergency_ = std::move(first);
}

bool run_control::emergency_stopped() const {
    const std::lock_guard lock(mutex_);
    return emergency_;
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
    const std::atomic_ref<bool> in_step(t.in_step);
    in_step.store(true, std::memory_order_relaxed);
    // Cleared however the step ends, so that only a step that has not returned is named stuck.
    const struct clear {
        const std::atomic_ref<bool>& flag;
        ~clear() { flag.store(false, std::memory_order_release); }
    } cleared{in_step};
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

/// A cohort with its deadline and the progress of its current deadline step.
struct realtime_scheduler::unit {
    cohort c;
    nanoseconds period{};
    nanoseconds next{};
    std::size_t chunk = 1;       ///< members taken at a time
    std::size_t components = 0;  ///< what its members step
    std::atomic<std::size_t> taken{0};
    std::atomic<std::size_t> done{0};
    std::atomic<bool> failed{false};
};

namespace {

template <class T>
bool later(const T* a, const T* b) {
    return a->next > b->next;
}

std::vector<cohort> one_each(const std::vector<task*>& tasks) {
    std::vector<cohort> out;
    out.reserve(tasks.size());
    for (task* t : tasks) {
        out.push_back({{t}, {}, {}});
    }
    return out;
}

}  // namespace

realtime_scheduler::realtime_scheduler(const std::vector<task*>& tasks, unsigned threads, run_control& control,
                                       std::chrono::steady_clock::time_point start)
    : realtime_scheduler(one_each(tasks), threads, control, start) {}

realtime_scheduler::realtime_scheduler(std::vector<cohort> cohorts, unsigned threads, run_control& control,
                                       std::chrono::steady_clock::time_point start)
    : control_(control), start_(start) {
    std::size_t tasks = 0;
    for (auto& c : cohorts) {
        if (c.members.empty()) {
            continue;
        }
        auto u = std::make_unique<unit>();
        u->period = c.members.front()->period;
        u->next = c.members.front()->next;
        if (std::any_of(c.members.begin(), c.members.end(), [&](const task* t) { return t->period != u->period; })) {
            throw std::invalid_argument("the members of a cohort must share one period");
        }
        tasks += c.members.size();
        for (const task* t : c.members) {
            u->components += t->components;
        }
        u->c = std::move(c);
        queue_.push_back(u.get());
        units_.push_back(std::move(u));
    }
    std::make_heap(queue_.begin(), queue_.end(), later<unit>);
    const auto n = std::max(1UL, std::min<std::size_t>(threads, tasks));
    for (auto& u : units_) {
        // Small enough chunks that the threads end a step together, big enough to take few atomics.
        u->chunk = std::clamp<std::size_t>(u->c.members.size() / (n * 16), 1, 64);
    }
    for (std::size_t i = 0; i < n; ++i) {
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
        if (!active_.empty()) {
            unit& u = *active_.front();
            lock.unlock();
            help(u);
            lock.lock();
            continue;
        }
        if (queue_.empty()) {
            wake_.wait(lock);
            continue;
        }
        unit* u = queue_.front();
        const auto due = start_ + u->next;
        if (std::chrono::steady_clock::now() < due) {
            // stop() wakes the threads; the timeout only bounds how long a stop of `control_` alone goes unseen.
            // A shorter one costs hundreds of worker processes a wakeup each, which is most of their idle time.
            wake_.wait_until(lock, std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(1000)));
            continue;
        }
        std::pop_heap(queue_.begin(), queue_.end(), later<unit>);
        queue_.pop_back();
        u->done = 0;
        u->taken = 0;
        if (u->c.begin) {
            u->c.begin();
        }
        if (u->c.members.size() > 1) {
            active_.push_back(u);
            wake_.notify_all();  // the idle threads help
        }
        lock.unlock();
        help(*u);
        lock.lock();
    }
}

void realtime_scheduler::help(unit& u) {
    const std::size_t n = u.c.members.size();
    for (std::size_t i = u.taken.fetch_add(u.chunk); i < n; i = u.taken.fetch_add(u.chunk)) {
        if (stopping_ || control_.stopping()) {
            return;  // the step is abandoned: the run ends
        }
        const std::size_t end = std::min(i + u.chunk, n);
        for (std::size_t j = i; j < end; ++j) {
            task& t = *u.c.members[j];
            const auto began = std::chrono::steady_clock::now();
            if (!run_step(t, control_, tick{u.next, t.steps})) {
                u.failed = true;
            }
            t.longest_step = std::max(t.longest_step, nanoseconds(std::chrono::steady_clock::now() - began));
            ++t.steps;
        }
        if (u.done.fetch_add(end - i) + (end - i) == n) {
            finish(u);
            return;
        }
    }
    // Nothing left to take: the others need not look at it (unless it already started its next step).
    const std::lock_guard lock(mutex_);
    if (u.taken >= n) {
        std::erase(active_, &u);
    }
}

void realtime_scheduler::finish(unit& u) {
    if (u.c.commit) {
        try {
            u.c.commit();
        } catch (const std::exception& e) {
            control_.fail(u.c.members.front()->ctx->name(),
                          fmt::format("publishing its cohort's states: {}", e.what()));
            u.failed = true;
        }
    }
    const auto step = advance_deadline(u.next, u.period, nanoseconds(std::chrono::steady_clock::now() - start_));
    for (task* t : u.c.members) {
        t->overruns += step.skipped > 0 ? 1 : 0;
        t->skipped += step.skipped;
        t->next = step.next;
    }
    control_.count_steps(u.components, step.skipped > 0);
    u.next = step.next;
    const std::lock_guard lock(mutex_);
    std::erase(active_, &u);
    if (!u.failed) {
        queue_.push_back(&u);
        std::push_heap(queue_.begin(), queue_.end(), later<unit>);
    }
    wake_.notify_one();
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
            // Few atomic operations for a big swarm's tasks, and an even end for a few heavy ones (block ranges).
            chunk_ = std::clamp<std::size_t>(n / ((threads_.size() + 1) * 64), 1, 64);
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
        const std::size_t chunk = chunk_;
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
    std::size_t chunk_ = 1;  ///< tasks taken at a time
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
    pool_->run(due_.size(), [&](std::size_t i) {
        if (due_[i]->target != nullptr) {
            run_step(*due_[i], control_, tick{now, due_[i]->steps});
        }
    });
    commit_();
    std::uint64_t stepped = 0;
    for (task* t : due_) {
        ++t->steps;
        t->next += t->period;
        stepped += t->target != nullptr ? t->components : 0;
    }
    control_.count_steps(stepped, false);  // the status's count, which the viewer's tick rate reads
    return true;
}

void run_virtual(std::vector<task*> tasks, unsigned threads, run_control& control, nanoseconds duration,
                 const std::function<void()>& commit, const std::function<bool()>& interrupted,
                 std::optional<double> speed) {
    virtual_clock clock(std::move(tasks), threads, control, duration, commit);
    const auto start = std::chrono::steady_clock::now();
    const auto paced = [&] {  // false once interrupted while waiting for the next tick's wall time
        if (!speed) {
            return true;
        }
        const auto due =
            start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(static_cast<double>(clock.next().count()) / 1e9 / *speed));
        for (auto now = std::chrono::steady_clock::now(); now < due; now = std::chrono::steady_clock::now()) {
            std::this_thread::sleep_for(
                std::min<std::chrono::steady_clock::duration>(due - now, std::chrono::milliseconds(50)));
            if (interrupted()) {
                return false;
            }
        }
        return true;
    };
    while (!interrupted() && paced() && clock.advance()) {
    }
}

}  // namespace maf
