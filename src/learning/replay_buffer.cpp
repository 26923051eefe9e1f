#include "replay_buffer.hpp"

namespace maf::learning {

replay_buffer::sample replay_buffer::draw(std::size_t n, std::mt19937_64& rng, const input_spec& input) const {
    std::vector<float> s(n * values_);
    std::vector<float> s2(n * values_);
    std::vector<float> a(n * action_width_);
    std::vector<float> r(n);
    std::vector<float> d(n);
    std::uniform_int_distribution<std::size_t> pick(0, size_ - 1);
    for (std::size_t k = 0; k < n; ++k) {
        const std::size_t i = pick(rng);
        std::copy_n(states_.begin() + static_cast<std::ptrdiff_t>(i * values_), values_,
                    s.begin() + static_cast<std::ptrdiff_t>(k * values_));
        std::copy_n(next_.begin() + static_cast<std::ptrdiff_t>(i * values_), values_,
                    s2.begin() + static_cast<std::ptrdiff_t>(k * values_));
        std::copy_n(actions_.begin() + static_cast<std::ptrdiff_t>(i * action_width_), action_width_,
                    a.begin() + static_cast<std::ptrdiff_t>(k * action_width_));
        r[k] = rewards_[i];
        d[k] = done_[i];
    }
    const auto b = static_cast<std::int64_t>(n);
    return {torch::from_blob(s.data(), input.shape(b), torch::kFloat32).clone(),
            action_values_ == 0
                ? torch::from_blob(a.data(), {b}, torch::kFloat32).to(torch::kInt64)
                : torch::from_blob(a.data(), {b, static_cast<std::int64_t>(action_values_)}, torch::kFloat32).clone(),
            torch::from_blob(r.data(), {b}, torch::kFloat32).clone(),
            torch::from_blob(s2.data(), input.shape(b), torch::kFloat32).clone(),
            torch::from_blob(d.data(), {b}, torch::kFloat32).clone()};
}

}  // namespace maf::learning
