#include "learning/dqn_controller.hpp"

#include <cmath>

#include <fmt/format.h>

#include "q_batch.hpp"

namespace maf::learning {

dqn_controller::dqn_controller(config_reader& config, shared_values& shared)
    : model_path_(std::filesystem::absolute(config.required<std::string>("model"))),
      input_(read_input_spec(config)),
      epsilon_(config.optional<double>("epsilon", 0)) {
    config.check(std::isfinite(epsilon_) && epsilon_ >= 0 && epsilon_ <= 1, "epsilon",
                 fmt::format("must be between 0 and 1, found {}", epsilon_));
    bool loaded = false;
    try {
        model_ =
            shared.get<q_model>(fmt::format("maf.learning.model {} {}", model_path_.string(), input_.describe()), [&] {
                loaded = true;
                return std::make_shared<q_model>(q_model::load(model_path_, input_));
            });
    } catch (const model_error& e) {
        throw config_error(config.path_of("model"), e.what());
    }
    // The drone that loaded the model counts it; each counts its input and the frames its encoder keeps.
    memory_bytes_ = (loaded ? model_->memory_bytes() : 0) + 2 * input_.values() * sizeof(float);
}

dqn_controller::~dqn_controller() = default;

std::string dqn_controller::batch_key(const std::filesystem::path& model, const input_spec& input) {
    return fmt::format("maf.learning.batch {} {}", std::filesystem::absolute(model).string(), input.describe());
}

void dqn_controller::init(context& ctx) {
    batch_ =
        ctx.services().get<q_batch>(batch_key(model_path_, input_), [&] { return std::make_shared<q_batch>(model_); });
    slot_ = batch_->join(ctx.id(), ctx.seed(), epsilon_);
}

void dqn_controller::observe(const swarm::drone_observation& o) {
    batch_->observe(slot_, o);
    observed_ = true;
}

swarm::action_id dqn_controller::predict(const swarm::drone_observation& o) {
    if (!observed_) {  // an agent that does not call observe()
        batch_->observe(slot_, o);
    }
    observed_ = false;
    return batch_->act(slot_);
}

}  // namespace maf::learning
