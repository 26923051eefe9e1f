#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <iostream>
#include <optional>
#include <span>

#include "commands.hpp"
#include "maf/config.hpp"
#include "record/field_png.hpp"
#include "runtime/experiment.hpp"
#include "swarm/field.hpp"
#include "swarm/field_3d.hpp"
#include "swarm/readers.hpp"

namespace maf::cli {

namespace {

/// `p` as a tuple of `dims` numbers (`[x, y]`, z 0, or `[x, y, z]`); nullopt when it is not such a list.
std::optional<std::array<double, 3>> tuple_of(const json& p, std::size_t dims) {
    if (!p.is_array() || p.size() != dims ||
        !std::all_of(p.begin(), p.end(), [](const json& v) { return v.is_number(); })) {
        return std::nullopt;
    }
    return std::array<double, 3>{p[0].get<double>(), p[1].get<double>(), dims == 3 ? p[2].get<double>() : 0.0};
}

/// A list of coordinate tuples of `dims` numbers each (`[x, y]` or `[x, y, z]`).
std::vector<std::array<double, 3>> read_tuples(config_reader& r, std::string_view key, std::size_t dims) {
    std::vector<std::array<double, 3>> out;
    const json* list = r.raw(key);
    if (list == nullptr) {
        return out;
    }
    const char* shape = dims == 2 ? "[x, y]" : "[x, y, z]";
    r.check(list->is_array(), key, fmt::format("expected an array of {} lists", shape));
    for (std::size_t i = 0; i < list->size(); ++i) {
        const auto t = tuple_of((*list)[i], dims);
        if (!t) {
            throw config_error(r.path_of(key) + fmt::format("[{}]", i),
                               fmt::format("expected {}, found {}", shape, describe((*list)[i])));
        }
        out.push_back(*t);
    }
    return out;
}

std::vector<swarm::vec2> planar_points(const std::vector<std::array<double, 3>>& tuples) {
    std::vector<swarm::vec2> out;
    out.reserve(tuples.size());
    for (const auto& t : tuples) {
        out.push_back({t[0], t[1]});
    }
    return out;
}

std::vector<swarm::vec3> spatial_points(const std::vector<std::array<double, 3>>& tuples) {
    std::vector<swarm::vec3> out;
    out.reserve(tuples.size());
    for (const auto& t : tuples) {
        out.push_back({t[0], t[1], t[2]});
    }
    return out;
}

/// `values` as a list of rows of `n` (row-major), as the golden file holds fields and pooled values.
template <class T>
json rows_of(std::span<const T> values, std::size_t n) {
    json rows = json::array();
    for (std::size_t row = 0; row * n < values.size(); ++row) {
        rows.push_back(std::vector<T>(values.begin() + static_cast<std::ptrdiff_t>(row * n),
                                      values.begin() + static_cast<std::ptrdiff_t>((row + 1) * n)));
    }
    return rows;
}

/// A cube of side `n` ([z][y][x]) as a list of planes of rows.
template <class T>
json planes_of(std::span<const T> values, std::size_t n) {
    json planes = json::array();
    for (std::size_t plane = 0; plane * n * n < values.size(); ++plane) {
        planes.push_back(rows_of(values.subspan(plane * n * n, n * n), n));
    }
    return planes;
}

/// The scenario's pooling function and its name.
std::pair<swarm::reward, std::string> read_pooling(config_reader& r) {
    auto pooling = r.optional<std::string>("pooling", "sum");
    const auto reward = swarm::parse_reward(pooling);
    r.check(reward.has_value(), "pooling", "expected sum, avg, min or max");
    return {*reward, std::move(pooling)};
}

/// A 3D scenario (its center has three coordinates, docs/perception-3d.md): the field as [s][r][q] (z, y, x),
/// the 27 pooled values as [l][i][j] and the action's name.
json evaluate_3d(config_reader& r, const std::array<double, 3>& center, bool reference) {
    const auto neighbours = spatial_points(read_tuples(r, "neighbours", 3));
    const auto points = spatial_points(read_tuples(r, "points_of_interest", 3));
    field::params_3d p = swarm::read_perception_3d(r);
    const auto [pooling, pooling_name] = read_pooling(r);
    p.pooling = pooling;
    const field::box space = swarm::read_box(r.object("space_limit"), field::box{});
    const field::scene_3d s{{center[0], center[1], center[2]}, neighbours, points, space};
    r.finish();

    const auto n = static_cast<std::size_t>(p.size);
    std::vector<float> values(n * n * n);
    field::pooled_3d g{};
    if (reference) {
        const auto f = field::reference_field_3d(s, p);
        std::copy(f.begin(), f.end(), values.begin());
        g = field::pool_3d<double>(f, p.size, p.pooling);
    } else {
        field::perception_3d fast(p);
        g = fast.field(s, values);
    }
    return {{"field", planes_of<float>(values, n)},
            {"pooled_" + pooling_name, planes_of<double>(g, 3)},
            {"action", swarm::spatial_actions[field::decide_index(g)].name}};
}

/// One case of the golden file's schema, evaluated.
json evaluate(const json& c, const std::string& path, bool reference, const std::filesystem::path& png) {
    config_reader r(c, path);
    for (const auto* expected : {"field", "pooled_sum", "action"}) {
        static_cast<void>(r.raw(expected));  // a golden case carries its expected outputs: accepted, ignored
    }
    const json* center = r.raw("center");
    if (center == nullptr) {
        r.missing("center");
    }
    const auto spatial_centre = tuple_of(*center, 3);
    const auto centre = spatial_centre ? spatial_centre : tuple_of(*center, 2);
    if (!centre) {
        throw config_error(r.path_of("center"), "expected [x, y] or [x, y, z], found " + describe(*center));
    }
    if (spatial_centre) {
        if (!png.empty()) {
            throw config_error(r.path_of("center"), "--png draws 2D fields only; this scenario is 3D");
        }
        return evaluate_3d(r, *centre, reference);
    }
    const auto neighbours = planar_points(read_tuples(r, "neighbours", 2));
    const auto points = planar_points(read_tuples(r, "points_of_interest", 2));
    field::params p = swarm::read_perception(r);
    const auto [pooling, pooling_name] = read_pooling(r);
    p.pooling = pooling;
    const swarm::limits limits = swarm::read_rect(r.object("space_limit"), swarm::limits{});
    const field::scene s{{(*centre)[0], (*centre)[1]}, neighbours, points, limits};
    r.finish();

    std::vector<float> values(static_cast<std::size_t>(p.size) * p.size);
    swarm::pooled g{};
    if (reference) {
        const auto f = field::reference_field(s, p);
        std::copy(f.begin(), f.end(), values.begin());
        g = field::pool<double>(f, p.size, p.pooling);
    } else {
        field::perception fast(p);
        g = fast.field(s, values);
    }
    if (!png.empty()) {
        record::write_field_png(png, values, p.size, g, field::decide(g),
                                fmt::format("field at ({:.3f}, {:.3f}), {} neighbours, {} points of interest",
                                            s.center.x, s.center.y, neighbours.size(), points.size()));
    }
    return {{"field", rows_of<float>(values, static_cast<std::size_t>(p.size))},
            {"pooled_" + pooling_name, rows_of<double>(g, 3)},
            {"action", swarm::to_string(field::decide(g))}};
}

}  // namespace

int field_command(const std::filesystem::path& scenario, bool reference, const std::filesystem::path& png) {
    const json doc = read_json_file(scenario);
    if (doc.is_object() && doc.contains("cases")) {
        if (!doc["cases"].is_array()) {
            throw config_error("cases", "expected an array of scenarios");
        }
        json results = json::array();
        for (std::size_t i = 0; i < doc["cases"].size(); ++i) {
            auto numbered = png;
            if (!png.empty()) {
                numbered.replace_filename(fmt::format("{}-{}{}", png.stem().string(), i, png.extension().string()));
            }
            results.push_back(evaluate(doc["cases"][i], fmt::format("cases[{}]", i), reference, numbered));
        }
        std::cout << json{{"results", results}}.dump() << '\n';
    } else {
        std::cout << evaluate(doc, "", reference, png).dump() << '\n';
    }
    return 0;
}

}  // namespace maf::cli
