#include "sim/swarm.hpp"

#include <fmt/format.h>

namespace maf::field {
void to_json(json& j, const vec2& v) {
    j = json{{"x", v.x}, {"y", v.y}};
}
void from_json(const json& j, vec2& v) {
    j.at("x").get_to(v.x);
    j.at("y").get_to(v.y);
}
}  // namespace maf::field

namespace maf::swarm {

void to_json(json& j, const drone_state& s) {
    j = json{{"x", s.x}, {"y", s.y}, {"z", s.z}, {"action", s.action}, {"field", s.field}};
}
void from_json(const json& j, drone_state& s) {
    j.at("x").get_to(s.x);
    j.at("y").get_to(s.y);
    j.at("z").get_to(s.z);
    j.at("action").get_to(s.action);
    j.at("field").get_to(s.field);
}

void to_json(json& j, const world_state& s) {
    j = json{{"space_limit",
              {{"x_min", s.space_limit.x_min},
               {"x_max", s.space_limit.x_max},
               {"y_min", s.space_limit.y_min},
               {"y_max", s.space_limit.y_max}}},
             {"points_of_interest", s.points_of_interest}};
}
void from_json(const json& j, world_state& s) {
    const auto& l = j.at("space_limit");
    s.space_limit = {l.at("x_min").get<double>(), l.at("x_max").get<double>(), l.at("y_min").get<double>(),
                     l.at("y_max").get<double>()};
    j.at("points_of_interest").get_to(s.points_of_interest);
}

field::vec2 read_point(config_reader& parent, std::string_view key, field::vec2 fallback) {
    config_reader r = parent.object(key);
    return {r.optional<double>("x", fallback.x), r.optional<double>("y", fallback.y)};
}

field::limits read_limits(config_reader& parent, std::string_view key) {
    config_reader r = parent.object(key);
    const field::limits d;
    field::limits l{r.optional<double>("x_min", d.x_min), r.optional<double>("x_max", d.x_max),
                    r.optional<double>("y_min", d.y_min), r.optional<double>("y_max", d.y_max)};
    r.check(l.x_min < l.x_max, "x_max", fmt::format("must be greater than x_min ({}), found {}", l.x_min, l.x_max));
    r.check(l.y_min < l.y_max, "y_max", fmt::format("must be greater than y_min ({}), found {}", l.y_min, l.y_max));
    return l;
}

namespace {

/// `{x, y}` as in experiment files, or `[x, y]` as in the golden cases.
field::vec2 read_xy(config_reader& config, std::string_view key, field::vec2 fallback) {
    const json* v = config.raw(key);
    if (v != nullptr && v->is_array()) {
        config.check(v->size() == 2 && (*v)[0].is_number() && (*v)[1].is_number(), key,
                     "expected [x, y] or {\"x\": .., \"y\": ..}, found " + describe(*v));
        return {(*v)[0].get<double>(), (*v)[1].get<double>()};
    }
    return read_point(config, key, fallback);
}

}  // namespace

field::params read_perception(config_reader& config) {
    field::params p;
    p.vicinity = read_xy(config, "vicinity_limit", p.vicinity);
    config.check(p.vicinity.x > 0 && p.vicinity.y > 0, "vicinity_limit", "the vicinity must be positive");
    if (const json* size = config.raw("field_size"); size != nullptr && size->is_array()) {
        // The golden cases' [size, size]; only square fields exist.
        config.check(size->size() == 2 && (*size)[0].is_number_integer() && (*size)[0] == (*size)[1], "field_size",
                     "expected a size or a square [size, size], found " + describe(*size));
        p.size = (*size)[0].get<int>();
    } else {
        p.size = config.optional<int>("field_size", p.size);
    }
    config.check(p.size >= 3, "field_size", fmt::format("must be at least 3, found {}", p.size));
    p.clip_size_factor = config.optional<double>("clip_size_factor", p.clip_size_factor);
    config.check(p.clip_size_factor >= 1, "clip_size_factor", "must be at least 1");
    p.sigma = config.positive("sigma", p.sigma);
    p.neighbour_amplitude = config.optional<double>("neighbour_amplitude", p.neighbour_amplitude);
    p.poi_amplitude = config.optional<double>("poi_amplitude", p.poi_amplitude);
    p.wall_value = config.optional<double>("wall_value", p.wall_value);
    return p;
}

}  // namespace maf::swarm
