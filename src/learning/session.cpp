#include "session.hpp"

namespace maf::learning {

json prepare_experiment(const json& doc, session_settings s) {
    if (s.model) {
        json c{{"model", s.model->string()},
               {"input", s.input.what == input_spec::kind::pooled ? "pooled" : "field"},
               {"epsilon", s.epsilon}};
        if (s.input.what == input_spec::kind::field) {
            c["frames"] = s.input.frames;
        }
        s.controller = json{{"class_name", "DQNController"}, {"params", {{"config", c}}}};
        s.needs_field = s.input.what == input_spec::kind::field;
    }
    return swarm::prepare_experiment(doc, s);
}

}  // namespace maf::learning
