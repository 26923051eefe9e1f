#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "maf/config.hpp"
#include "record/field_png.hpp"
#include "runtime/experiment.hpp"
#include "swarm/field.hpp"
#include "swarm/readers.hpp"

namespace maf::cli {

namespace {

std::vector<swarm::vec2> read_points(config_reader& r, std::string_view key) {
    std::vector<swarm::vec2> out;
    const json* list = r.raw(key);
    if (list == nullptr) {
        return out;
    }
    r.check(list->is_array(), key, "expected an array of [x, y] pairs");
    for (std::size_t i = 0; i < list->size(); ++i) {
        const json& p = (*list)[i];
        if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) {
            throw config_error(r.path_of(key) + fmt::format("[{}]", i), "expected [x, y], found " + describe(p));
        }
        out.push_back({p[0].get<double>(), p[1].get<double>()});
    }
    return out;
}

swarm::vec2 read_center(config_reader& r) {
    const json* p = r.raw("center");
    if (p == nullptr) {
        r.missing("center");
    }
    if (!p->is_array() || p->size() != 2 || !(*p)[0].is_number() || !(*p)[1].is_number()) {
        throw config_error(r.path_of("center"), "expected [x, y], found " + describe(*p));
    }
    return {(*p)[0].get<double>(), (*p)[1].get<double>()};
}

/// One case of the golden file's schema, evaluated.
json evaluate(const json& c, const std::string& path, bool reference, const std::filesystem::path& png) {
    config_reader r(c, path);
    const auto neighbours = read_points(r, "neighbours");
    const auto points = read_points(r, "points_of_interest");
    field::params p = swarm::read_perception(r);
    const auto pooling = r.optional<std::string>("pooling", "sum");
    const auto reward = swarm::parse_reward(pooling);
    r.check(reward.has_value(), "pooling", "expected sum, avg, min or max");
    p.pooling = *reward;
    const swarm::limits limits = swarm::read_rect(r.object("space_limit"), swarm::limits{});
    const field::scene s{read_center(r), neighbours, points, limits};
    for (const auto* expected : {"field", "pooled_sum", "action"}) {
        static_cast<void>(r.raw(expected));  // a golden case carries its expected outputs: accepted, ignored
    }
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
    json rows = json::array();
    for (int row = 0; row < p.size; ++row) {
        rows.push_back(std::vector<float>(values.begin() + static_cast<std::ptrdiff_t>(row) * p.size,
                                          values.begin() + static_cast<std::ptrdiff_t>(row + 1) * p.size));
    }
    json pooled = json::array();
    for (int i = 0; i < 3; ++i) {
        pooled.push_back({g[swarm::pooled_index(i, 0)], g[swarm::pooled_index(i, 1)], g[swarm::pooled_index(i, 2)]});
    }
    return {{"field", rows}, {"pooled_" + pooling, pooled}, {"action", swarm::to_string(field::decide(g))}};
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
