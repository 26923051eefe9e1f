#include "record/sweep.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "maf/config.hpp"
#include "maf/record_file.hpp"
#include "record/metrics.hpp"
#include "record/plot.hpp"

namespace maf::record {

using nlohmann::json;

namespace {

/// A file's JSON; a mistake in it names `what` (the key that named the file) when it is not the sweep file itself.
json read_json(const std::filesystem::path& file, const std::string& what) {
    try {
        return read_json_file(file);
    } catch (const config_error& e) {
        if (what.empty()) {
            throw;
        }
        throw config_error(what, e.what());
    }
}

/// At most 100,000 runs, checked before they are made.
void check_run_count(std::size_t runs) {
    if (runs > 100000) {
        throw config_error("parameters", fmt::format("{} runs or more: at most 100,000", runs));
    }
}

/// A parameter's values: a list, or {"from", "to", "step"} (both ends included).
std::vector<json> read_values(const json& v, const std::string& path) {
    if (v.is_array()) {
        if (v.empty()) {
            throw config_error(path, "a parameter needs at least one value");
        }
        return {v.begin(), v.end()};
    }
    config_reader r(v, path);
    const double from = r.required<double>("from");
    const double to = r.required<double>("to");
    const double step = r.required<double>("step");
    r.finish();
    if (!(step > 0) || !std::isfinite(from) || !std::isfinite(to) || to < from) {
        throw config_error(path,
                           fmt::format("a range needs from <= to and step > 0, found {} to {} by {}", from, to, step));
    }
    const auto n = static_cast<std::size_t>(std::floor((to - from) / step + 1e-9)) + 1;
    if (n > 10000) {
        throw config_error(path, fmt::format("a range of {} values: at most 10,000", n));
    }
    std::vector<json> out;
    for (std::size_t k = 0; k < n; ++k) {
        out.emplace_back(from + static_cast<double>(k) * step);
    }
    return out;
}

/// The parts of a JSON path: keys, and indices or "*" in brackets.
std::vector<std::string> split_path(std::string_view path) {
    std::vector<std::string> parts;
    std::string key;
    for (std::size_t i = 0; i < path.size(); ++i) {
        const char c = path[i];
        if (c == '.' || c == '[') {
            if (!key.empty()) {
                parts.push_back(key);
                key.clear();
            }
            if (c == '[') {
                const auto close = path.find(']', i);
                if (close == std::string_view::npos) {
                    throw std::invalid_argument("an unclosed [");
                }
                parts.push_back("[" + std::string(path.substr(i + 1, close - i - 1)));
                i = close;
            }
        } else {
            key += c;
        }
    }
    if (!key.empty()) {
        parts.push_back(key);
    }
    return parts;
}

void set_at(json& node, const std::vector<std::string>& parts, std::size_t k, const json& value,
            std::string_view path) {
    const std::string& part = parts[k];
    const bool last = k + 1 == parts.size();
    const auto missing = [&](const std::string& what) {
        return config_error(std::string(path), fmt::format("the experiment has no {}", what));
    };
    if (part.front() == '[') {
        if (!node.is_array()) {
            throw missing(fmt::format("array where {} is asked", part + "]"));
        }
        const std::string index = part.substr(1);
        if (index == "*") {
            for (auto& e : node) {
                last ? static_cast<void>(e = value) : set_at(e, parts, k + 1, value, path);
            }
            return;
        }
        std::size_t i = 0;
        try {
            i = std::stoul(index);
        } catch (const std::exception&) {
            throw config_error(std::string(path), fmt::format("[{}] is not an index", index));
        }
        if (i >= node.size()) {
            throw missing(fmt::format("element [{}] (the array has {})", i, node.size()));
        }
        last ? static_cast<void>(node[i] = value) : set_at(node[i], parts, k + 1, value, path);
        return;
    }
    if (!node.is_object() || !node.contains(part)) {
        // The last key may be new (a default the file does not spell out); the objects leading to it may not.
        if (last && node.is_object()) {
            node[part] = value;
            return;
        }
        throw missing(fmt::format("key \"{}\"", part));
    }
    last ? static_cast<void>(node[part] = value) : set_at(node[part], parts, k + 1, value, path);
}

}  // namespace

void set_json_path(json& doc, std::string_view path, const json& value) {
    std::vector<std::string> parts;
    try {
        parts = split_path(path);
    } catch (const std::invalid_argument& e) {
        throw config_error(std::string(path), e.what());
    }
    if (parts.empty()) {
        throw config_error(std::string(path), "an empty path");
    }
    set_at(doc, parts, 0, value, path);
}

sweep_spec read_sweep(const std::filesystem::path& file) {
    json doc = read_json(file, "");
    config_reader r(doc, "");
    sweep_spec s;
    s.name = file.stem().string();
    s.experiment = file.parent_path() / r.required<std::string>("experiment");
    s.document = read_json(s.experiment, "experiment");
    s.clock = r.optional<std::string>("clock", "virtual");
    r.check(s.clock == "virtual" || s.clock == "realtime", "clock",
            fmt::format("expected \"virtual\" or \"realtime\", found \"{}\"", s.clock));
    s.duration_s = r.maybe<double>("duration");
    r.check(!s.duration_s || *s.duration_s > 0, "duration", "must be greater than 0 seconds");
    s.threshold_m = r.positive("threshold", 0.3);
    if (const json* seeds = r.raw("seeds")) {
        r.check(seeds->is_array() && !seeds->empty(), "seeds", "a list of seeds (integers >= 0)");
        for (const auto& v : *seeds) {
            r.check(v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0), "seeds",
                    fmt::format("a seed is an integer >= 0, found {}", describe(v)));
            s.seeds.push_back(v.get<std::uint64_t>());
        }
        r.check(r.raw("repetitions") == nullptr, "repetitions", "give seeds or repetitions, not both");
    } else {
        const auto n = r.optional<unsigned>("repetitions", 1);
        r.check(n >= 1 && n <= 10000, "repetitions", "must be 1 to 10,000");
        for (unsigned k = 0; k < n; ++k) {
            s.seeds.push_back(k);
        }
    }
    const json* grid = r.raw("parameters");
    const json* listed = r.raw("combinations");
    r.check((grid == nullptr) != (listed == nullptr), grid != nullptr ? "combinations" : "parameters",
            "give either parameters (a full grid) or combinations (a list), not both or neither");
    if (grid != nullptr) {
        r.check(grid->is_object() && !grid->empty(), "parameters", "an object of JSON path: values");
        for (const auto& [path, values] : grid->items()) {
            s.parameters.push_back({path, read_values(values, "parameters." + path)});
        }
        // The count before the grid: 6 parameters of 100 values would take gigabytes to build, then be refused.
        std::size_t count = s.seeds.size();
        for (const auto& p : s.parameters) {
            count *= p.values.size();  // every factor is at least 1 and the product is checked at each step
            check_run_count(count);
        }
        // the parameters keep the file's order only for nlohmann's ordered JSON; a map sorts them, which is
        // also an order the user can predict
        s.combinations = {{}};
        for (const auto& p : s.parameters) {
            std::vector<std::vector<json>> next;
            for (const auto& c : s.combinations) {
                for (const auto& v : p.values) {
                    next.push_back(c);
                    next.back().push_back(v);
                }
            }
            s.combinations = std::move(next);
        }
    } else {
        r.check(listed->is_array() && !listed->empty() && listed->front().is_object(), "combinations",
                "a list of objects of JSON path: value");
        for (const auto& [path, unused] : listed->front().items()) {
            s.parameters.push_back({path, {}});
        }
        for (std::size_t k = 0; k < listed->size(); ++k) {
            const json& c = (*listed)[k];
            std::vector<json> values;
            for (auto& p : s.parameters) {
                if (!c.is_object() || !c.contains(p.path) || c.size() != s.parameters.size()) {
                    throw config_error(fmt::format("combinations[{}]", k),
                                       "every combination sets the same parameters as the first");
                }
                values.push_back(c[p.path]);
                p.values.push_back(c[p.path]);
            }
            s.combinations.push_back(std::move(values));
        }
    }
    check_run_count(s.combinations.size() * s.seeds.size());
    r.finish();
    for (std::size_t k = 0; k < s.combinations.size(); ++k) {
        static_cast<void>(sweep_experiment(s, k));  // every path reaches the experiment
    }
    return s;
}

std::vector<sweep_run> sweep_runs(const sweep_spec& s) {
    std::vector<sweep_run> runs;
    for (std::size_t k = 0; k < s.combinations.size(); ++k) {
        for (const auto seed : s.seeds) {
            runs.push_back({k, seed, fmt::format("c{}-s{}", k, seed)});
        }
    }
    return runs;
}

json sweep_experiment(const sweep_spec& s, std::size_t k) {
    json doc = s.document;
    for (std::size_t p = 0; p < s.parameters.size(); ++p) {
        set_json_path(doc, s.parameters[p].path, s.combinations.at(k)[p]);
    }
    return doc;
}

void write_sweep_csv(const std::filesystem::path& file, const sweep_spec& s, const std::vector<sweep_result>& results) {
    std::ostringstream out;
    out << "run";
    for (const auto& p : s.parameters) {
        out << ',' << p.path;
    }
    out << ",seed,status,wall_s";
    for (const auto& [name, unused] : summary_figures(json::object())) {
        out << ',' << name;
    }
    out << '\n';
    for (const auto& r : results) {
        out << r.run.name;
        for (const auto& v : s.combinations[r.run.combination]) {
            out << ',' << (v.is_string() ? v.get<std::string>() : v.dump());
        }
        out << fmt::format(",{},{},{:.3f}", r.run.seed, r.ok ? "ok" : (r.interrupted ? "interrupted" : "failed"),
                           r.wall_s);
        for (const auto& [name, v] : summary_figures(r.ok ? r.metrics : json::object())) {
            out << ',' << (std::isfinite(v) ? fmt::format("{:.6g}", v) : "");
        }
        out << '\n';
    }
    write_record(file, out.view());
}

void write_sweep_plot(const std::filesystem::path& file, const sweep_spec& s,
                      const std::vector<sweep_result>& results) {
    std::vector<series> panels;
    const auto names = summary_figures(json::object());
    for (std::size_t f = 0; f < names.size(); ++f) {
        for (std::size_t p = 0; p < s.parameters.size(); ++p) {
            // x: the parameter's value (its position among the values when it is not a number)
            std::map<double, std::vector<double>> by_value;
            for (const auto& r : results) {
                if (!r.ok) {
                    continue;
                }
                const json& v = s.combinations[r.run.combination][p];
                const auto& values = s.parameters[p].values;
                const double x = v.is_number()
                                     ? v.get<double>()
                                     : static_cast<double>(std::find(values.begin(), values.end(), v) - values.begin());
                const double y = summary_figures(r.metrics)[f].second;
                if (std::isfinite(y)) {
                    by_value[x].push_back(y);
                }
            }
            series line{fmt::format("{} against {}", names[f].first, s.parameters[p].path), {}, {}, {}, {}};
            for (const auto& [x, ys] : by_value) {
                double sum = 0;
                for (const double y : ys) {
                    sum += y;
                }
                line.x.push_back(x);
                line.y.push_back(sum / static_cast<double>(ys.size()));
                line.low.push_back(*std::min_element(ys.begin(), ys.end()));
                line.high.push_back(*std::max_element(ys.begin(), ys.end()));
            }
            panels.push_back(std::move(line));
        }
    }
    write_line_charts(file,
                      fmt::format("sweep {}: {} runs, {} seeds each (mean, and the range over seeds and the other "
                                  "parameters)",
                                  s.name, results.size(), s.seeds.size()),
                      "parameter value", panels);
}

}  // namespace maf::record
