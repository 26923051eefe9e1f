#include "maf/status.hpp"

namespace maf {

void to_json(json& j, const run_status& s) {
    j = json{{"experiment", s.experiment}, {"running", s.running}, {"wall_s", s.wall_s},
             {"components", s.components}, {"steps", s.steps},     {"overruns", s.overruns}};
}

void from_json(const json& j, run_status& s) {
    j.at("experiment").get_to(s.experiment);
    j.at("running").get_to(s.running);
    j.at("wall_s").get_to(s.wall_s);
    j.at("components").get_to(s.components);
    j.at("steps").get_to(s.steps);
    j.at("overruns").get_to(s.overruns);
}

}  // namespace maf
