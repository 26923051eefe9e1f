#include "q_batch.hpp"

#include <algorithm>
#include <array>

namespace maf::learning {

q_batch::q_batch(std::shared_ptr<const q_model> model) : model_(std::move(model)), values_(model_->input().values()) {}

std::size_t q_batch::join(std::string id, std::uint64_t seed, double exploration, double speed) {
    const std::lock_guard lock(mutex_);
    // Until the first evaluation: STOP, or no velocity.
    const std::vector<float> start = model_->head() == model_head::q_values
                                         ? std::vector<float>{static_cast<float>(model_->input().actions().stop())}
                                         : std::vector<float>(model_->outputs(), 0.0F);
    slots_.push_back({std::move(id), input_encoder(model_->input()), std::mt19937_64(seed), exploration, speed, false,
                      start, start});
    inputs_.resize(slots_.size() * values_, 0.0F);
    return slots_.size() - 1;
}

void q_batch::observe(std::size_t slot, const swarm::drone_observation& o) {
    const std::lock_guard lock(mutex_);
    auto& s = slots_[slot];
    s.encoder.encode(o, std::span<float>(inputs_).subspan(slot * values_, values_));
    s.dirty = true;
}

void q_batch::evaluate() {
    pending_.clear();
    for (std::size_t i = 0; i < slots_.size(); ++i) {
        if (slots_[i].dirty) {
            pending_.push_back(i);
        }
    }
    std::span<const float> inputs = inputs_;  // the usual tick: every slot, no copy
    if (pending_.size() != slots_.size()) {
        scratch_.resize(pending_.size() * values_);
        for (std::size_t k = 0; k < pending_.size(); ++k) {
            std::copy_n(inputs_.begin() + static_cast<std::ptrdiff_t>(pending_[k] * values_), values_,
                        scratch_.begin() + static_cast<std::ptrdiff_t>(k * values_));
        }
        inputs = scratch_;
    }
    if (model_->head() == model_head::q_values) {
        const auto greedy = model_->greedy(inputs, pending_.size());
        for (std::size_t k = 0; k < pending_.size(); ++k) {
            slots_[pending_[k]].greedy.assign(1, static_cast<float>(greedy[k]));
        }
    } else {
        const auto out = model_->q_values(inputs, pending_.size());
        const std::size_t d = model_->outputs();
        for (std::size_t k = 0; k < pending_.size(); ++k) {
            const auto row = out.begin() + static_cast<std::ptrdiff_t>(k * d);
            slots_[pending_[k]].greedy.assign(row, row + static_cast<std::ptrdiff_t>(d));
        }
    }
    for (const std::size_t i : pending_) {
        slots_[i].dirty = false;
    }
    ++passes_;
}

swarm::action_id q_batch::act(std::size_t slot) {
    const std::lock_guard lock(mutex_);
    if (slots_[slot].dirty) {
        evaluate();
    }
    auto& s = slots_[slot];
    s.last = s.greedy;
    if (model_->head() == model_head::q_values) {
        if (s.exploration > 0 && std::uniform_real_distribution<double>(0, 1)(s.rng) < s.exploration) {
            const int actions = static_cast<int>(model_->input().actions().size());
            s.last.assign(1, static_cast<float>(std::uniform_int_distribution<int>(0, actions - 1)(s.rng)));
        }
        return swarm::action_id::at(static_cast<std::size_t>(s.last.front()));
    }
    std::array<double, 3> v{};
    for (std::size_t k = 0; k < s.last.size(); ++k) {
        if (s.exploration > 0) {
            s.last[k] += static_cast<float>(std::normal_distribution<double>(0, s.exploration)(s.rng));
        }
        s.last[k] = std::clamp(s.last[k], -1.0F, 1.0F);
        v[k] = s.last[k] * s.speed;
    }
    return swarm::action_id::velocity({v[0], v[1], v[2]});
}

std::size_t q_batch::size() const {
    const std::lock_guard lock(mutex_);
    return slots_.size();
}

std::span<const float> q_batch::input(std::size_t slot) const {
    return std::span<const float>(inputs_).subspan(slot * values_, values_);
}

void q_batch::set_exploration(double exploration) {
    const std::lock_guard lock(mutex_);
    for (auto& s : slots_) {
        s.exploration = exploration;
    }
}

std::uint64_t q_batch::forward_passes() const {
    const std::lock_guard lock(mutex_);
    return passes_;
}

}  // namespace maf::learning
