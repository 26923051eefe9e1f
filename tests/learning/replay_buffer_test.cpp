// The experience replay of Double DQN: what it keeps, what it forgets, what a batch holds.

#include "replay_buffer.hpp"

#include <gtest/gtest.h>

#include <set>

namespace maf::test {
namespace {

using learning::input_spec;
using learning::replay_buffer;

/// Transition i: the state is {i, i}, the action i % 9, the reward i / 10, the next state {i + 0.5, i + 0.5},
/// done when i is even.
void add_transition(replay_buffer& replay, int i) {
    const float s = static_cast<float>(i);
    const std::vector<float> state(input_spec{}.values(), s);
    const std::vector<float> next(input_spec{}.values(), s + 0.5F);
    replay.add(state, static_cast<std::size_t>(i % 9), i / 10.0, next, i % 2 == 0);
}

TEST(replay_buffer, keeps_the_latest_transitions_up_to_its_capacity_each_whole) {
    replay_buffer replay(3, input_spec{}.values());
    EXPECT_EQ(replay.size(), 0U);
    for (int i = 0; i < 5; ++i) {
        add_transition(replay, i);
        EXPECT_EQ(replay.size(), std::min<std::size_t>(i + 1, 3));
    }
    std::mt19937_64 rng(7);
    const auto b = replay.draw(200, rng, input_spec{});
    ASSERT_EQ(b.s.size(0), 200);
    EXPECT_EQ(b.s.sizes(), input_spec{}.shape(200));
    std::set<int> seen;
    for (int k = 0; k < 200; ++k) {
        const int i = static_cast<int>(b.s[k].flatten()[0].item<float>());
        seen.insert(i);
        EXPECT_EQ(b.a[k].item<std::int64_t>(), i % 9) << "a transition is drawn whole";
        EXPECT_FLOAT_EQ(b.r[k].item<float>(), static_cast<float>(i / 10.0));
        EXPECT_FLOAT_EQ(b.s2[k].flatten()[0].item<float>(), static_cast<float>(i) + 0.5F);
        EXPECT_EQ(b.done[k].item<float>(), i % 2 == 0 ? 1.0F : 0.0F);
    }
    EXPECT_EQ(seen, (std::set<int>{2, 3, 4})) << "the two oldest made room; the others are all drawn";
}

TEST(replay_buffer, the_same_seed_draws_the_same_batch) {
    replay_buffer replay(100, input_spec{}.values());
    for (int i = 0; i < 100; ++i) {
        add_transition(replay, i);
    }
    std::mt19937_64 a(3);
    std::mt19937_64 b(3);
    std::mt19937_64 c(4);
    const auto first = replay.draw(32, a, input_spec{});
    EXPECT_TRUE(torch::equal(first.s, replay.draw(32, b, input_spec{}).s));
    EXPECT_FALSE(torch::equal(first.s, replay.draw(32, c, input_spec{}).s));
}

TEST(replay_buffer, keeps_a_continuous_action_with_its_transition) {
    replay_buffer replay(4, input_spec{}.values(), 2);
    for (int i = 0; i < 4; ++i) {
        const std::vector<float> state(input_spec{}.values(), static_cast<float>(i));
        const std::vector<float> action{static_cast<float>(i) / 4, -static_cast<float>(i) / 8};
        replay.add(state, action, i, state, false);
    }
    std::mt19937_64 rng(5);
    const auto b = replay.draw(16, rng, input_spec{});
    ASSERT_EQ(b.a.sizes(), (std::vector<std::int64_t>{16, 2}));
    EXPECT_EQ(b.a.scalar_type(), torch::kFloat32);
    for (std::int64_t k = 0; k < 16; ++k) {
        const float i = b.s[k][0].item<float>();
        EXPECT_FLOAT_EQ(b.a[k][0].item<float>(), i / 4) << "the action drawn is the one of its state";
        EXPECT_FLOAT_EQ(b.a[k][1].item<float>(), -i / 8);
        EXPECT_FLOAT_EQ(b.r[k].item<float>(), i);
    }
}

}  // namespace
}  // namespace maf::test
