#include "learning/dqn_controller.hpp"

#include <cmath>

#include <fmt/format.h>

#include "q_batch.hpp"

namespace maf::learning {

network_controller::network_controller(config_reader& config, shared_values& shared, model_head head)
    : model_path_(std::filesystem::absolute(config.required<std::string>("model"))),
      input_(read_input_spec(config)),
      head_(head) {
    if (head == model_head::q_values) {
        exploration_ = config.optional<double>("epsilon", 0);
        config.check(std::isfinite(exploration_) && exploration_ >= 0 && exploration_ <= 1, "epsilon",
                     fmt::format("must be between 0 and 1, found {}", exploration_));
    } else {
        exploration_ = config.optional<double>("noise", 0);
        config.check(std::isfinite(exploration_) && exploration_ >= 0 && exploration_ <= 2, "noise",
                     fmt::format("must be between 0 and 2 (a deviation of the actor's [-1, 1] outputs), found {}",
                                 exploration_));
        speed_ = config.positive("max_speed", 0.5);
    }
    bool loaded = false;
    try {
        model_ =
            shared.get<q_model>(fmt::format("maf.learning.model {} {}", model_path_.string(), input_.describe()), [&] {
                loaded = true;
                return std::make_shared<q_model>(q_model::load(model_path_, input_, head_));
            });
    } catch (const model_error& e) {
        throw config_error(config.path_of("model"), e.what());
    }
    if (model_->head() != head_) {  // another drone's controller loaded the same file as the other kind
        throw config_error(config.path_of("model"),
                           fmt::format("{} is flown by both a DQNController and an ActorController: a file is one or "
                                       "the other",
                                       model_path_.string()));
    }
    // The drone that loaded the model counts it; each counts its input and the frames its encoder keeps.
    memory_bytes_ = (loaded ? model_->memory_bytes() : 0) + 2 * input_.values() * sizeof(float);
}

network_controller::~network_controller() = default;

std::string network_controller::batch_key(const std::filesystem::path& model, const input_spec& input) {
    return fmt::format("maf.learning.batch {} {}", std::filesystem::absolute(model).string(), input.describe());
}

void network_controller::init(context& ctx) {
    batch_ =
        ctx.services().get<q_batch>(batch_key(model_path_, input_), [&] { return std::make_shared<q_batch>(model_); });
    slot_ = batch_->join(ctx.id(), ctx.seed(), exploration_, speed_);
}

void network_controller::observe(const swarm::drone_observation& o) {
    batch_->observe(slot_, o);
    observed_ = true;
}

swarm::action_id network_controller::predict(const swarm::drone_observation& o) {
    if (!observed_) {  // an agent that does not call observe()
        batch_->observe(slot_, o);
    }
    observed_ = false;
    return batch_->act(slot_);
}

}  // namespace maf::learning
