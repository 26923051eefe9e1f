#include "q_batch.hpp"

namespace maf::learning {

q_batch::q_batch(std::shared_ptr<const q_model> model) : model_(std::move(model)), values_(model_->input().values()) {}

std::size_t q_batch::join(std::string id, std::uint64_t seed, double epsilon) {
    const std::lock_guard lock(mutex_);
    const std::size_t stop = model_->input().actions().stop();
    slots_.push_back(
        {std::move(id), input_encoder(model_->input()), std::mt19937_64(seed), epsilon, false, stop, stop});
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
    std::vector<std::size_t> greedy;
    if (pending_.size() == slots_.size()) {
        greedy = model_->greedy(inputs_, slots_.size());  // the usual tick: no copy
    } else {
        scratch_.resize(pending_.size() * values_);
        for (std::size_t k = 0; k < pending_.size(); ++k) {
            std::copy_n(inputs_.begin() + static_cast<std::ptrdiff_t>(pending_[k] * values_), values_,
                        scratch_.begin() + static_cast<std::ptrdiff_t>(k * values_));
        }
        greedy = model_->greedy(scratch_, pending_.size());
    }
    for (std::size_t k = 0; k < pending_.size(); ++k) {
        slots_[pending_[k]].greedy = greedy[k];
        slots_[pending_[k]].dirty = false;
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
    if (s.epsilon > 0 && std::uniform_real_distribution<double>(0, 1)(s.rng) < s.epsilon) {
        const int actions = static_cast<int>(model_->input().actions().size());
        s.last = static_cast<std::size_t>(std::uniform_int_distribution<int>(0, actions - 1)(s.rng));
    }
    return swarm::action_id::at(s.last);
}

std::size_t q_batch::size() const {
    const std::lock_guard lock(mutex_);
    return slots_.size();
}

std::span<const float> q_batch::input(std::size_t slot) const {
    return std::span<const float>(inputs_).subspan(slot * values_, values_);
}

void q_batch::set_epsilon(double epsilon) {
    const std::lock_guard lock(mutex_);
    for (auto& s : slots_) {
        s.epsilon = epsilon;
    }
}

std::uint64_t q_batch::forward_passes() const {
    const std::lock_guard lock(mutex_);
    return passes_;
}

}  // namespace maf::learning
