// Double DQN's learner: the online and the target Q-network (docs/learning.md).

#include "training.hpp"

namespace maf::learning {

namespace {

class dqn_learner final : public learner {
public:
    dqn_learner(const online_settings& s, const common_settings& c)
        : s_(s),
          online_(std::make_shared<q_model>(initial_model(s, c, model_head::q_values, "dqn"))),
          target_(online_->clone()),
          optimiser_(online_->internals().parameters(), torch::optim::AdamOptions(s.learning_rate)) {}

    std::shared_ptr<q_model> policy() override { return online_; }

    double update(const replay_buffer::sample& b) override {
        const double loss = ddqn_update(online_->internals(), target_.internals(), optimiser_, b, s_);
        if (++updates_ % s_.target_update == 0) {
            soft_update(target_.internals().module, online_->internals().module, 1);
        }
        return loss;
    }

private:
    const online_settings& s_;
    std::shared_ptr<q_model> online_;
    q_model target_;
    torch::optim::Adam optimiser_;
    std::uint64_t updates_ = 0;
};

}  // namespace

void soft_update(torch::jit::Module& target, const torch::jit::Module& online, double tau) {
    const torch::NoGradGuard no_grad;
    const auto targets = target.parameters();  // the list outlives its iterator
    auto to = targets.begin();
    for (const auto& from : online.parameters()) {
        auto t = *to;
        if (tau >= 1) {
            t.copy_(from);
        } else {
            t.mul_(1 - tau).add_(from, tau);
        }
        ++to;
    }
}

double ddqn_update(q_model::impl& online, q_model::impl& target, torch::optim::Optimizer& optimiser,
                   const replay_buffer::sample& b, const online_settings& s) {
    const auto q = online.forward(b.s).gather(1, b.a.unsqueeze(1)).squeeze(1);
    torch::Tensor y;
    {
        const torch::NoGradGuard no_grad;
        const auto next = online.forward(b.s2).argmax(1, true);
        const auto q_next = target.forward(b.s2).gather(1, next).squeeze(1);
        y = b.r + s.gamma * (1 - b.done) * q_next;
    }
    const auto loss =
        torch::nn::functional::huber_loss(q, y, torch::nn::functional::HuberLossFuncOptions().delta(s.huber_delta));
    const double value = finite_loss(loss, "a Double DQN update");  // before the step spreads it to the weights
    optimiser.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(optimiser.param_groups().front().params(), s.grad_clip);
    optimiser.step();
    return value;
}

std::unique_ptr<learner> make_dqn_learner(const online_settings& s, const common_settings& c) {
    return std::make_unique<dqn_learner>(s, c);
}

}  // namespace maf::learning
