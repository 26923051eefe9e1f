#include "session.hpp"

#include "runtime/experiment.hpp"

namespace maf::learning {

json prepare_experiment(const json& doc, session_settings s) {
    if (s.model) {
        json c{{"model", s.model->string()},
               {"input", s.input.what == input_spec::kind::pooled ? "pooled" : "field"},
               {"epsilon", s.epsilon}};
        if (s.input.what == input_spec::kind::field) {
            c["frames"] = s.input.frames;
        }
        if (s.input.dimensions != 2) {
            c["dimensions"] = s.input.dimensions;
        }
        s.controller = json{{"class_name", "DQNController"}, {"params", {{"config", c}}}};
        s.needs_field = s.input.what == input_spec::kind::field;
    }
    return swarm::prepare_experiment(doc, s);
}

int learner_dimensions(const json& doc, const std::filesystem::path& source, const session_settings& s, registry& reg) {
    const experiment ex = load_experiment(prepare_experiment(doc, s), source, {}, reg, component_checks::layout_only);
    return agents_dimensions(ex, "DQNController", "the drones a model flies");
}

}  // namespace maf::learning
