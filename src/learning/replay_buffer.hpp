#pragma once
// The experience replay of Double DQN training.

#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <span>
#include <vector>

#include "learning/model.hpp"

namespace maf::learning {

/// Uniform experience replay of fixed capacity: the oldest transition makes room for a new one.
class replay_buffer {
public:
    replay_buffer(std::size_t capacity, std::size_t values) : capacity_(capacity), values_(values) {
        states_.resize(capacity * values);
        next_.resize(capacity * values);
        actions_.resize(capacity);
        rewards_.resize(capacity);
        done_.resize(capacity);
    }
    /// A transition; `a` is the action's index in the drones' table.
    void add(std::span<const float> s, std::size_t a, double r, std::span<const float> s2, bool done) {
        const std::size_t i = head_;
        std::copy(s.begin(), s.end(), states_.begin() + static_cast<std::ptrdiff_t>(i * values_));
        std::copy(s2.begin(), s2.end(), next_.begin() + static_cast<std::ptrdiff_t>(i * values_));
        actions_[i] = static_cast<std::int64_t>(a);
        rewards_[i] = static_cast<float>(r);
        done_[i] = done ? 1.0F : 0.0F;
        head_ = (head_ + 1) % capacity_;
        size_ = std::min(size_ + 1, capacity_);
    }
    [[nodiscard]] std::size_t size() const noexcept { return size_; }

    struct sample {
        torch::Tensor s, a, r, s2, done;
    };
    /// `n` transitions drawn uniformly with replacement, as tensors of `input`'s shape.
    [[nodiscard]] sample draw(std::size_t n, std::mt19937_64& rng, const input_spec& input) const;

private:
    std::size_t capacity_;
    std::size_t values_;
    std::vector<float> states_;
    std::vector<float> next_;
    std::vector<std::int64_t> actions_;
    std::vector<float> rewards_;
    std::vector<float> done_;
    std::size_t head_ = 0;
    std::size_t size_ = 0;
};

}  // namespace maf::learning
