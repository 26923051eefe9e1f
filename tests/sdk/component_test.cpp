// The SDK's run services: the emergency stop that SIGQUIT, the viewer and components pull.

#include "maf/component.hpp"

#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

#include "runtime/scheduler.hpp"

namespace maf {
namespace {

TEST(emergency_stop, runs_its_listeners_in_order_once_then_ends_the_run) {
    run_services services;
    emergency_stop& e = services.emergency();
    std::vector<std::string> heard;
    e.listen([&](const std::string& why) { heard.push_back("first: " + why); });
    e.listen([&](const std::string& why) { heard.push_back("second: " + why); });
    e.on_pull([&](const std::string& why) { heard.push_back("end: " + why); });
    EXPECT_FALSE(e.pulled());
    e.pull("SIGQUIT");
    e.pull("the viewer's stop button");
    EXPECT_TRUE(e.pulled());
    EXPECT_EQ(heard, (std::vector<std::string>{"first: SIGQUIT", "second: SIGQUIT", "end: SIGQUIT"}));
    e.listen([&](const std::string& why) { heard.push_back("late: " + why); });
    EXPECT_EQ(heard.back(), "late: SIGQUIT") << "a listener that comes after the pull runs at once";
}

TEST(emergency_stop, pulled_from_many_threads_at_once_it_acts_once) {
    emergency_stop e;
    std::atomic<int> calls{0};
    e.listen([&](const std::string&) { ++calls; });
    std::vector<std::thread> pullers;
    for (int i = 0; i < 8; ++i) {
        pullers.emplace_back([&, i] { e.pull("puller " + std::to_string(i)); });
    }
    for (auto& t : pullers) {
        t.join();
    }
    EXPECT_EQ(calls, 1);
}

TEST(run_control, an_emergency_runs_its_first_step_then_fails_the_run_saying_why_once) {
    run_control control;
    int first = 0;
    control.on_emergency([&](const std::string& why) {
        ++first;
        EXPECT_EQ(why, "SIGQUIT");
        EXPECT_FALSE(control.stopping()) << "the motors go off before anything else stops";
        control.emergency("again, from the listener");  // what the components' emergency stop does back
    });
    control.emergency("SIGQUIT");
    control.emergency("twice");
    EXPECT_EQ(first, 1);
    EXPECT_TRUE(control.emergency_stopped());
    EXPECT_TRUE(control.stopping());
    EXPECT_TRUE(control.failed());
    EXPECT_EQ(control.reason(), "emergency stop (SIGQUIT)");
}

}  // namespace
}  // namespace maf
