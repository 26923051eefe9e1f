#include "runtime/scheduler.hpp"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <set>
#include <thread>

#include "comm/memory_communicator.hpp"

namespace maf {
namespace {

using namespace std::chrono_literals;
using std::chrono::nanoseconds;

TEST(advance_deadline, keeps_a_fixed_rate_without_drift) {
    const auto s = advance_deadline(100ms, 10ms, 104ms);
    EXPECT_EQ(s.next, 110ms);
    EXPECT_EQ(s.skipped, 0U);
    EXPECT_EQ(advance_deadline(100ms, 10ms, 110ms).next, 110ms);  // finishing exactly on the next tick is on time
}

TEST(advance_deadline, skips_the_ticks_an_overrun_missed) {
    const auto s = advance_deadline(0ms, 10ms, 35ms);
    EXPECT_EQ(s.next, 40ms);
    EXPECT_EQ(s.skipped, 3U);
    const auto t = advance_deadline(0ms, 10ms, 11ms);
    EXPECT_EQ(t.next, 20ms);
    EXPECT_EQ(t.skipped, 1U);
}

/// A component that records its ticks and the threads it ran on.
class recorder final : public log_handler {
public:
    explicit recorder(std::chrono::milliseconds work = 0ms) : work_(work) {}
    void step(context&, const tick& t) override {
        std::this_thread::sleep_for(work_);
        const std::lock_guard lock(mutex);
        ticks.push_back(t);
        threads.insert(std::this_thread::get_id());
    }
    std::mutex mutex;
    std::vector<tick> ticks;
    std::set<std::thread::id> threads;

private:
    std::chrono::milliseconds work_;
};

struct harness {
    explicit harness(bool staged = false) : comm(config, {staged, "", nullptr}) {}
    task add(recorder& r, nanoseconds period) {
        contexts.push_back(std::make_unique<context>(
            comm, "", spdlog::default_logger(),
            component_identity{"x", "recorder " + std::to_string(contexts.size()), "test", period, 0}, services,
            [this](std::string_view why) { control.request_stop(std::string(why)); }));
        return task{&r, contexts.back().get(), period};
    }
    json empty = json::object();
    config_reader config{empty, ""};
    run_services services;
    memory_communicator comm;
    run_control control;
    std::vector<std::unique_ptr<context>> contexts;
};

TEST(realtime_scheduler, steps_at_exact_multiples_of_the_period) {
    harness h;
    recorder r;
    task t = h.add(r, 5ms);
    {
        realtime_scheduler s({&t}, 1, h.control, std::chrono::steady_clock::now());
        std::this_thread::sleep_for(100ms);
    }
    ASSERT_GE(r.ticks.size(), 2U);
    for (std::size_t i = 0; i < r.ticks.size(); ++i) {
        EXPECT_EQ(r.ticks[i].now % 5ms, 0ns) << i;
        EXPECT_EQ(r.ticks[i].index, i);
    }
    EXPECT_EQ(t.steps, r.ticks.size());
}

TEST(realtime_scheduler, counts_overruns_of_a_step_longer_than_its_period) {
    harness h;
    recorder slow(30ms);
    task t = h.add(slow, 10ms);
    {
        realtime_scheduler s({&t}, 1, h.control, std::chrono::steady_clock::now());
        std::this_thread::sleep_for(150ms);
    }
    ASSERT_GE(t.steps, 1U);
    EXPECT_EQ(t.overruns, t.steps);  // each step takes three periods
    EXPECT_GE(t.skipped, 2 * t.steps);
    EXPECT_GE(t.longest_step, 30ms);
}

TEST(realtime_scheduler, many_components_share_a_small_pool) {
    harness h;
    std::vector<std::unique_ptr<recorder>> recorders;
    std::vector<task> tasks;
    tasks.reserve(40);
    for (int i = 0; i < 40; ++i) {
        recorders.push_back(std::make_unique<recorder>());
        tasks.push_back(h.add(*recorders.back(), 20ms));
    }
    std::vector<task*> pointers;
    for (auto& t : tasks) {
        pointers.push_back(&t);
    }
    {
        realtime_scheduler s(pointers, 2, h.control, std::chrono::steady_clock::now());
        ASSERT_TRUE(std::all_of(recorders.begin(), recorders.end(), [](auto& r) {
            for (int i = 0; i < 500; ++i) {
                {
                    const std::lock_guard lock(r->mutex);
                    if (!r->ticks.empty()) {
                        return true;
                    }
                }
                std::this_thread::sleep_for(10ms);
            }
            return false;
        }));
    }
    std::set<std::thread::id> all;
    for (auto& r : recorders) {
        all.insert(r->threads.begin(), r->threads.end());
    }
    EXPECT_LE(all.size(), 2U);
}

TEST(realtime_scheduler, a_throwing_step_fails_the_run_with_the_component_name) {
    class thrower final : public log_handler {
    public:
        void step(context&, const tick&) override { throw std::runtime_error("boom"); }
    };
    harness h;
    thrower bad;
    h.contexts.push_back(std::make_unique<context>(h.comm, "", spdlog::default_logger(),
                                                   component_identity{"x", "agents[3] (Bad)", "test", 10ms, 0},
                                                   h.services, [](std::string_view) {}));
    task t{&bad, h.contexts.back().get(), 10ms};
    realtime_scheduler s({&t}, 1, h.control, std::chrono::steady_clock::now());
    for (int i = 0; i < 500 && !h.control.stopping(); ++i) {
        std::this_thread::sleep_for(10ms);
    }
    EXPECT_TRUE(h.control.failed());
    EXPECT_EQ(h.control.reason(), "agents[3] (Bad) failed: boom");
}

TEST(run_virtual, steps_every_task_at_its_own_period_and_commits_once_per_instant) {
    harness h(true);
    recorder a;
    recorder b;
    task ta = h.add(a, 3ms);
    task tb = h.add(b, 5ms);
    int commits = 0;
    run_virtual(
        {&ta, &tb}, 2, h.control, 30ms, [&] { ++commits; }, [] { return false; });
    EXPECT_EQ(a.ticks.size(), 10U);
    EXPECT_EQ(b.ticks.size(), 6U);
    EXPECT_EQ(commits, 14);  // 0 3 5 6 9 10 12 15 18 20 21 24 25 27
    EXPECT_EQ(b.ticks.back().now, 25ms);
    EXPECT_EQ(h.control.reason(), "duration reached");
}

TEST(run_virtual, stops_when_interrupted) {
    harness h(true);
    recorder a;
    task ta = h.add(a, 1ms);
    int calls = 0;
    run_virtual(
        {&ta}, 1, h.control, 1000ms, [] {}, [&] { return ++calls > 5; });
    EXPECT_EQ(a.ticks.size(), 5U);
}

}  // namespace
}  // namespace maf
