#include "session.hpp"

#include "runtime/experiment.hpp"

namespace maf::learning {

json prepare_experiment(const json& doc, session_settings s) {
    if (s.model) {
        json c{{"model", s.model->string()}, {"input", s.input.what == input_spec::kind::pooled ? "pooled" : "field"}};
        if (s.head == model_head::q_values) {
            c["epsilon"] = s.exploration;
        } else {
            c["noise"] = s.exploration;
            c["max_speed"] = s.max_speed;
        }
        if (s.input.what == input_spec::kind::field) {
            c["frames"] = s.input.frames;
        }
        if (s.input.dimensions != 2) {
            c["dimensions"] = s.input.dimensions;
        }
        s.controller = json{{"class_name", controller_class(s.head)}, {"params", {{"config", c}}}};
        s.needs_field = s.input.what == input_spec::kind::field;
    }
    return swarm::prepare_experiment(doc, s);
}

int learner_dimensions(const json& doc, const std::filesystem::path& source, const session_settings& s, registry& reg) {
    const experiment ex = load_experiment(prepare_experiment(doc, s), source, {}, reg, component_checks::layout_only);
    return agents_dimensions(ex, controller_class(s.head), "the drones a model flies");
}

}  // namespace maf::learning
