// TD3's learner (Fujimoto et al. 2018): an actor, twin critics, their targets, target policy smoothing and a
// delayed actor update (docs/continuous-actions.md).

#include <array>

#include "training.hpp"

namespace maf::learning {

namespace {

torch::Tensor run(torch::jit::Module& m, const torch::Tensor& x) {
    return m.forward({x}).toTensor();
}

class td3_learner final : public learner {
public:
    td3_learner(const online_settings& s, const common_settings& c)
        : s_(s),
          actor_(std::make_shared<q_model>(initial_model(s, c, model_head::velocity, "td3"))),
          actor_target_(actor_->clone()),
          noise_rng_(c.seed ^ 0x5851f42d4c957f2dULL) {
        // A critic sees the flattened input and the action: Q(s, a).
        const auto in = static_cast<std::int64_t>(c.input.values() + actor_->outputs());
        std::mt19937_64 init(c.seed + 1);
        for (std::size_t k = 0; k < critics_.size(); ++k) {
            critics_[k] = mlp_module("MafCritic", in, s.td3.critic_hidden, 1, false, init);
            critic_targets_[k] = critics_[k].deepcopy();
        }
        actor_optimiser_ = std::make_unique<torch::optim::Adam>(actor_->internals().parameters(),
                                                                torch::optim::AdamOptions(s.td3.actor_learning_rate));
        critic_optimiser_ = std::make_unique<torch::optim::Adam>(parameters_of({&critics_[0], &critics_[1]}),
                                                                 torch::optim::AdamOptions(s.learning_rate));
    }

    std::shared_ptr<q_model> policy() override { return actor_; }

    double update(const replay_buffer::sample& b) override {
        const auto& t = s_.td3;
        torch::Tensor y;
        {
            const torch::NoGradGuard no_grad;
            const auto next = actor_target_.internals().forward(b.s2);
            const auto a2 = (next + smoothing(next.sizes())).clamp(-1, 1);
            const auto x2 = torch::cat({torch::flatten(b.s2, 1), a2}, 1);
            const auto q2 = torch::min(run(critic_targets_[0], x2), run(critic_targets_[1], x2)).squeeze(1);
            y = b.r + s_.gamma * (1 - b.done) * q2;
        }
        const auto x = torch::cat({torch::flatten(b.s, 1), b.a}, 1);
        const auto loss =
            torch::mse_loss(run(critics_[0], x).squeeze(1), y) + torch::mse_loss(run(critics_[1], x).squeeze(1), y);
        const double value = finite_loss(loss, "a TD3 critic update");
        critic_optimiser_->zero_grad();
        loss.backward();
        torch::nn::utils::clip_grad_norm_(critic_optimiser_->param_groups().front().params(), s_.grad_clip);
        critic_optimiser_->step();
        if (++updates_ % t.policy_delay == 0) {
            const auto chosen = actor_->internals().forward(b.s);
            const auto actor_loss = -run(critics_[0], torch::cat({torch::flatten(b.s, 1), chosen}, 1)).mean();
            static_cast<void>(finite_loss(actor_loss, "a TD3 actor update"));
            actor_optimiser_->zero_grad();
            actor_loss.backward();
            torch::nn::utils::clip_grad_norm_(actor_optimiser_->param_groups().front().params(), s_.grad_clip);
            actor_optimiser_->step();
            soft_update(actor_target_.internals().module, actor_->internals().module, t.tau);
            for (std::size_t k = 0; k < critics_.size(); ++k) {
                soft_update(critic_targets_[k], critics_[k], t.tau);
            }
        }
        return value;
    }

private:
    /// The target action's smoothing noise, from our own generator so that a seed repeats everywhere.
    torch::Tensor smoothing(c10::IntArrayRef shape) {
        std::vector<float> v(static_cast<std::size_t>(shape[0] * shape[1]));
        std::normal_distribution<double> n(0, s_.td3.target_noise);
        for (auto& e : v) {
            e = static_cast<float>(std::clamp(n(noise_rng_), -s_.td3.noise_clip, s_.td3.noise_clip));
        }
        return torch::from_blob(v.data(), shape, torch::kFloat32).clone();
    }

    const online_settings& s_;
    std::shared_ptr<q_model> actor_;
    q_model actor_target_;
    std::array<torch::jit::Module, 2> critics_;
    std::array<torch::jit::Module, 2> critic_targets_;
    std::unique_ptr<torch::optim::Adam> actor_optimiser_;
    std::unique_ptr<torch::optim::Adam> critic_optimiser_;
    std::mt19937_64 noise_rng_;
    std::uint64_t updates_ = 0;
};

}  // namespace

std::unique_ptr<learner> make_td3_learner(const online_settings& s, const common_settings& c) {
    return std::make_unique<td3_learner>(s, c);
}

}  // namespace maf::learning
