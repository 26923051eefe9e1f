#include "runtime/scheduler.hpp"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

#include <deque>
#include <set>
#include <thread>

#include "comm/memory_communicator.hpp"
#include "support.hpp"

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
    harness() : comm(config, {"", nullptr}) {}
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

/// A cohort of `n` recorders at `period`, with a commit that checks every member stepped before it.
struct cohort_harness {
    cohort_harness(std::size_t n, nanoseconds period, std::chrono::milliseconds work = 0ms) {
        for (std::size_t i = 0; i < n; ++i) {
            recorders.push_back(std::make_unique<recorder>(work));
            tasks.push_back(h.add(*recorders.back(), period));
        }
        for (auto& t : tasks) {
            c.members.push_back(&t);
        }
        c.commit = [this] {
            const std::size_t k = ++commits;
            for (auto& r : recorders) {
                const std::lock_guard lock(r->mutex);
                complete = complete && r->ticks.size() == k;
            }
        };
    }
    harness h;
    std::vector<std::unique_ptr<recorder>> recorders;
    std::deque<task> tasks;
    cohort c;
    std::atomic<std::size_t> commits{0};
    std::atomic<bool> complete{true};  ///< at every commit, every member had stepped once more
};

TEST(realtime_scheduler, a_cohort_steps_every_member_at_each_deadline_then_commits_once) {
    cohort_harness ch(100, 10ms);
    {
        realtime_scheduler s({ch.c}, 2, ch.h.control, std::chrono::steady_clock::now());
        ASSERT_TRUE(test::eventually([&] { return ch.commits >= 5; }));
    }
    EXPECT_TRUE(ch.complete);
    for (std::size_t i = 0; i < ch.recorders.size(); ++i) {
        const auto& ticks = ch.recorders[i]->ticks;
        ASSERT_GE(ticks.size(), ch.commits.load() - 1) << i;  // a step under way at the stop is not committed
        for (std::size_t k = 0; k < ticks.size(); ++k) {
            EXPECT_EQ(ticks[k].now, ch.recorders[0]->ticks[k].now) << "member " << i << ", step " << k;
            EXPECT_EQ(ticks[k].now % 10ms, 0ns);
            EXPECT_EQ(ticks[k].index, k);
        }
        EXPECT_EQ(ch.tasks[i].steps, ticks.size());
    }
}

TEST(realtime_scheduler, idle_threads_help_step_a_cohort) {
    cohort_harness ch(2, 50ms, 20ms);  // each member's step takes 20 ms: the second thread takes the other
    {
        realtime_scheduler s({ch.c}, 2, ch.h.control, std::chrono::steady_clock::now());
        ASSERT_TRUE(test::eventually([&] { return ch.commits >= 4; }));
    }
    std::set<std::thread::id> all;
    for (auto& r : ch.recorders) {
        all.insert(r->threads.begin(), r->threads.end());
    }
    EXPECT_EQ(all.size(), 2U);
}

TEST(realtime_scheduler, a_cohort_that_overruns_skips_the_periods_it_missed) {
    cohort_harness ch(3, 10ms, 30ms);  // on one thread a step takes 90 ms: nine periods
    {
        realtime_scheduler s({ch.c}, 1, ch.h.control, std::chrono::steady_clock::now());
        ASSERT_TRUE(test::eventually([&] { return ch.commits >= 2; }));
    }
    for (const auto& t : ch.tasks) {
        ASSERT_GE(t.steps, 2U);
        EXPECT_GE(t.overruns, ch.commits.load());
        EXPECT_GE(t.skipped, 8 * ch.commits.load());
        EXPECT_EQ(t.next % 10ms, 0ns);
    }
}

TEST(realtime_scheduler, a_cohort_and_components_of_other_periods_each_keep_their_own_deadlines) {
    cohort_harness ch(20, 10ms);
    recorder alone;
    task t = ch.h.add(alone, 7ms);
    {
        realtime_scheduler s({ch.c, cohort{{&t}, {}, {}}}, 2, ch.h.control, std::chrono::steady_clock::now());
        ASSERT_TRUE(test::eventually([&] {
            const std::lock_guard lock(alone.mutex);
            return ch.commits >= 5 && alone.ticks.size() >= 5;
        }));
    }
    EXPECT_TRUE(ch.complete);
    for (std::size_t k = 0; k < alone.ticks.size(); ++k) {
        EXPECT_EQ(alone.ticks[k].now % 7ms, 0ns) << k;
        if (k > 0) {
            EXPECT_GT(alone.ticks[k].now, alone.ticks[k - 1].now);
        }
    }
    for (const auto& tk : ch.recorders[0]->ticks) {
        EXPECT_EQ(tk.now % 10ms, 0ns);
    }
}

TEST(realtime_scheduler, a_failing_commit_fails_the_run) {
    cohort_harness ch(2, 10ms);
    ch.c.commit = [] { throw communicator_error("server gone"); };
    realtime_scheduler s({ch.c}, 2, ch.h.control, std::chrono::steady_clock::now());
    ASSERT_TRUE(test::eventually([&] { return ch.h.control.stopping(); }));
    EXPECT_TRUE(ch.h.control.failed());
    EXPECT_EQ(ch.h.control.reason(), "recorder 0 failed: publishing its cohort's states: server gone");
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
    harness h;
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
    harness h;
    recorder a;
    task ta = h.add(a, 1ms);
    int calls = 0;
    run_virtual(
        {&ta}, 1, h.control, 1000ms, [] {}, [&] { return ++calls > 5; });
    EXPECT_EQ(a.ticks.size(), 5U);
}

}  // namespace
}  // namespace maf
