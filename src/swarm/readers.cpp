#include "swarm/readers.hpp"

#include <fmt/format.h>

namespace maf::swarm {

vec2 read_point(config_reader& parent, std::string_view key, vec2 fallback) {
    config_reader r = parent.object(key);
    return {r.optional<double>("x", fallback.x), r.optional<double>("y", fallback.y)};
}

vec3 read_xyz_object(config_reader& parent, std::string_view key, vec3 fallback) {
    config_reader r = parent.object(key);
    return {r.optional<double>("x", fallback.x), r.optional<double>("y", fallback.y),
            r.optional<double>("z", fallback.z)};
}

limits read_rect(config_reader r, std::optional<limits> fallback) {
    const auto side = [&](std::string_view key, double limits::*member) {
        return fallback ? r.optional<double>(key, (*fallback).*member) : r.required<double>(key);
    };
    const limits l{side("x_min", &limits::x_min), side("x_max", &limits::x_max), side("y_min", &limits::y_min),
                   side("y_max", &limits::y_max)};
    r.check(l.x_min < l.x_max, "x_max", fmt::format("must be greater than x_min ({}), found {}", l.x_min, l.x_max));
    r.check(l.y_min < l.y_max, "y_max", fmt::format("must be greater than y_min ({}), found {}", l.y_min, l.y_max));
    return l;
}

box read_box(config_reader r, std::optional<box> fallback) {
    const limits planar = read_rect(
        r, fallback ? std::optional(limits{fallback->x_min, fallback->x_max, fallback->y_min, fallback->y_max})
                    : std::nullopt);
    const auto side = [&](std::string_view key, double box::*member) {
        return fallback ? r.optional<double>(key, (*fallback).*member) : r.required<double>(key);
    };
    const box b{
        planar.x_min, planar.x_max, planar.y_min, planar.y_max, side("z_min", &box::z_min), side("z_max", &box::z_max)};
    r.check(b.z_min < b.z_max, "z_max", fmt::format("must be greater than z_min ({}), found {}", b.z_min, b.z_max));
    return b;
}

namespace {

/// `{x, y, z}` as in experiment files, or `[x, y, z]` as in the golden cases.
vec3 read_xyz(config_reader& config, std::string_view key, vec3 fallback) {
    const json* v = config.raw(key);
    if (v != nullptr && v->is_array()) {
        config.check(v->size() == 3 && (*v)[0].is_number() && (*v)[1].is_number() && (*v)[2].is_number(), key,
                     "expected [x, y, z] or {\"x\": .., \"y\": .., \"z\": ..}, found " + describe(*v));
        return {(*v)[0].get<double>(), (*v)[1].get<double>(), (*v)[2].get<double>()};
    }
    return read_xyz_object(config, key, fallback);
}

/// `{x, y}` as in experiment files, or `[x, y]` as in the golden cases.
vec2 read_xy(config_reader& config, std::string_view key, vec2 fallback) {
    const json* v = config.raw(key);
    if (v != nullptr && v->is_array()) {
        config.check(v->size() == 2 && (*v)[0].is_number() && (*v)[1].is_number(), key,
                     "expected [x, y] or {\"x\": .., \"y\": ..}, found " + describe(*v));
        return {(*v)[0].get<double>(), (*v)[1].get<double>()};
    }
    return read_point(config, key, fallback);
}

/// Every parameter but the vicinity.
field::params read_perception_rest(config_reader& config) {
    field::params p;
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

}  // namespace

config_keys altitude_band_keys() {
    return {described_key("altitude_band", "{min, max}", "{0.2, 2}", "the heights the drone keeps to while flying (m)"),
            key_of<double>("altitude_band.min", 0.2, "never below this (m)"),
            key_of<double>("altitude_band.max", 2.0, "never above this (m)")};
}

std::pair<double, double> read_altitude_band(config_reader& config) {
    config_reader band = config.object("altitude_band");
    const std::pair<double, double> b{band.optional<double>("min", 0.2), band.optional<double>("max", 2.0)};
    band.check(b.first <= b.second, "max", fmt::format("must be at least min ({}), found {}", b.first, b.second));
    return b;
}

config_keys perception_keys() {
    const field::params p;
    return {
        described_key("vicinity_limit", "{x, y} or [x, y]", "{0.5, 0.5}",
                      "half-widths in m of the square the drone perceives around itself"),
        key_of<double>("vicinity_limit.x", p.vicinity.x, "half-width of the perceived square along x (m)"),
        key_of<double>("vicinity_limit.y", p.vicinity.y, "half-width of the perceived square along y (m)"),
        key_of<int>("field_size", p.size, "cells per side of the field (or [n, n]); at least 3"),
        key_of<double>("clip_size_factor", p.clip_size_factor,
                       "the field is computed this many times larger, then clipped (>= 1)"),
        key_of<double>("sigma", p.sigma, "width of each gaussian, in cells"),
        key_of<double>("neighbour_amplitude", p.neighbour_amplitude,
                       "height of a neighbour's gaussian (negative: repels)"),
        key_of<double>("poi_amplitude", p.poi_amplitude, "height of a point of interest's gaussian"),
        key_of<double>("wall_value", p.wall_value, "value of the field beyond the arena's walls"),
    };
}

field::params_3d read_perception_3d(config_reader& config) {
    field::params_3d p;
    p.vicinity = read_xyz(config, "vicinity_limit", p.vicinity);
    config.check(p.vicinity.x > 0 && p.vicinity.y > 0 && p.vicinity.z > 0, "vicinity_limit",
                 "the vicinity must be positive");
    // The rest as in 2D, with the 2D reader's checks.
    const json* size = config.raw("field_size");
    config.check(size == nullptr || size->is_number_integer(), "field_size", "expected a number of cells a side");
    const field::params planar = read_perception_rest(config);
    p.size = planar.size;
    p.clip_size_factor = planar.clip_size_factor;
    p.sigma = planar.sigma;
    p.neighbour_amplitude = planar.neighbour_amplitude;
    p.poi_amplitude = planar.poi_amplitude;
    p.wall_value = planar.wall_value;
    return p;
}

field::params read_perception(config_reader& config) {
    field::params p = read_perception_rest(config);
    p.vicinity = read_xy(config, "vicinity_limit", p.vicinity);
    config.check(p.vicinity.x > 0 && p.vicinity.y > 0, "vicinity_limit", "the vicinity must be positive");
    return p;
}

}  // namespace maf::swarm
