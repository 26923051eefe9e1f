#pragma once
// The experience replay of the online trainings (Double DQN, TD3).

#include <torch/types.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "learning/model.hpp"

namespace maf::learning {

/// Uniform experience replay of fixed capacity: the oldest transition makes room for a new one. Its states
/// have `values` floats; its actions are an index into the drones' table (`action_values` 0: discrete) or
/// `action_values` floats (a continuous action).
class replay_buffer {
public:
    replay_buffer(std::size_t capacity, std::size_t values, std::size_t action_values = 0)
        : capacity_(capacity),
          values_(values),
          action_values_(action_values),
          action_width_(std::max<std::size_t>(1, action_values)) {
        states_.resize(capacity * values);
        next_.resize(capacity * values);
        actions_.resize(capacity * action_width_);
        rewards_.resize(capacity);
        done_.resize(capacity);
    }
    /// A transition; `a` holds the action's index in the drones' table (discrete) or its `action_values`.
    void add(std::span<const float> s, std::span<const float> a, double r, std::span<const float> s2, bool done) {
        const std::size_t i = head_;
        std::copy(s.begin(), s.end(), states_.begin() + static_cast<std::ptrdiff_t>(i * values_));
        std::copy(s2.begin(), s2.end(), next_.begin() + static_cast<std::ptrdiff_t>(i * values_));
        std::copy_n(a.begin(), action_width_, actions_.begin() + static_cast<std::ptrdiff_t>(i * action_width_));
        rewards_[i] = static_cast<float>(r);
        done_[i] = done ? 1.0F : 0.0F;
        head_ = (head_ + 1) % capacity_;
        size_ = std::min(size_ + 1, capacity_);
    }
    /// A transition of a discrete action, the index `a`.
    void add(std::span<const float> s, std::size_t a, double r, std::span<const float> s2, bool done) {
        const auto index = static_cast<float>(a);
        add(s, std::span<const float>(&index, 1), r, s2, done);
    }
    [[nodiscard]] std::size_t size() const noexcept { return size_; }

    struct sample {
        torch::Tensor s, a, r, s2, done;
    };
    /// `n` transitions drawn uniformly with replacement, as tensors of `input`'s shape; `a` is [n] indices
    /// (int64) or [n, action_values] floats.
    [[nodiscard]] sample draw(std::size_t n, std::mt19937_64& rng, const input_spec& input) const;

private:
    std::size_t capacity_;
    std::size_t values_;
    std::size_t action_values_;
    std::size_t action_width_;
    std::vector<float> states_;
    std::vector<float> next_;
    std::vector<float> actions_;  // an index is exact in a float below 2^24
    std::vector<float> rewards_;
    std::vector<float> done_;
    std::size_t head_ = 0;
    std::size_t size_ = 0;
};

}  // namespace maf::learning
