#pragma once
// What `maf train` and `maf eval` share: experiments made ready for learning (swarm/session.hpp, with
// DQNController), and the reward of each tick.

#include <filesystem>
#include <optional>

#include <nlohmann/json.hpp>

#include "learning/model.hpp"
#include "maf/registry.hpp"
#include "swarm/session.hpp"

namespace maf::learning {

using nlohmann::json;
using swarm::reward_tracker;

/// How an experiment document is changed for a lock-step learning run.
struct session_settings : swarm::session_settings {
    std::optional<std::filesystem::path> model;  ///< drones flown by this model; none: as written
    model_head head = model_head::q_values;      ///< ... by a DQNController, or an ActorController
    input_spec input;
    double exploration = 0;  ///< the drones' epsilon (DQN) or noise (actor)
    double max_speed = 0.5;  ///< an ActorController's
};

/// The controller class that flies a model of `head`.
[[nodiscard]] inline const char* controller_class(model_head head) noexcept {
    return head == model_head::q_values ? "DQNController" : "ActorController";
}

/// swarm::prepare_experiment, with a DQNController or an ActorController for `model` on every agent that has a
/// controller (a `pooled` input lets the drones skip building the field). Throws config_error.
[[nodiscard]] json prepare_experiment(const json& doc, session_settings s);

/// The dimensions (2 or 3) of the drones that the model of `s` flies in `doc` (all must agree: one network
/// serves them), from the experiment's layout. Throws config_error.
[[nodiscard]] int learner_dimensions(const json& doc, const std::filesystem::path& source, const session_settings& s,
                                     registry& reg);

}  // namespace maf::learning
