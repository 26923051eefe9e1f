#include "record/metrics.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "field/field.hpp"

namespace maf::record {

namespace {

using nlohmann::json;

/// The fields of one CSV line (RFC 4180 quoting).
std::vector<std::string> split_csv(const std::string& line) {
    std::vector<std::string> out(1);
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
        const char c = line[i];
        if (quoted) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
                out.back() += '"';
                ++i;
            } else if (c == '"') {
                quoted = false;
            } else {
                out.back() += c;
            }
        } else if (c == '"') {
            quoted = true;
        } else if (c == ',') {
            out.emplace_back();
        } else {
            out.back() += c;
        }
    }
    return out;
}

/// Rows of a CSV file with the expected header.
std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& file, const std::string& header) {
    std::ifstream in(file);
    if (!in) {
        throw std::runtime_error(
            fmt::format("cannot read {}: is this a run directory of a PositionLogger?", file.string()));
    }
    std::string line;
    std::getline(in, line);
    if (line != header) {
        throw std::runtime_error(fmt::format("{} starts with \"{}\", expected \"{}\"", file.string(), line, header));
    }
    std::vector<std::vector<std::string>> rows;
    while (std::getline(in, line)) {
        if (!line.empty()) {
            rows.push_back(split_csv(line));
        }
    }
    return rows;
}

struct sample {
    std::string agent;
    double x;
    double y;
};

std::optional<field::limits> limits_of(const std::filesystem::path& run_dir) {
    std::ifstream in(run_dir / "config.json");
    if (!in) {
        return std::nullopt;
    }
    const json config = json::parse(in);
    for (const auto& env : config.value("environments", json::array())) {
        const auto& c = env.value("params", json::object()).value("config", json::object());
        if (c.contains("space_limit")) {
            const auto& l = c["space_limit"];
            return field::limits{l.value("x_min", -2.5), l.value("x_max", 1.5), l.value("y_min", -1.0),
                                 l.value("y_max", 2.0)};
        }
    }
    return std::nullopt;
}

}  // namespace

json run_metrics(const std::filesystem::path& run_dir, double close_threshold_m) {
    std::map<std::string, std::vector<sample>> by_time;  // time_s as written, in order of time
    std::map<double, std::vector<field::vec2>> points;
    for (const auto& row : read_csv(run_dir / "positions.csv", "time_s,agent_id,x,y,z,action")) {
        if (row.size() != 6) {
            throw std::runtime_error(fmt::format("positions.csv: a row has {} fields, expected 6", row.size()));
        }
        by_time[row[0]].push_back({row[1], std::stod(row[2]), std::stod(row[3])});
    }
    for (const auto& row : read_csv(run_dir / "points_of_interest.csv", "time_s,index,x,y")) {
        points[std::stod(row[0])].push_back({std::stod(row[2]), std::stod(row[3])});
    }
    std::vector<std::pair<double, const std::vector<sample>*>> steps;
    for (const auto& [t, samples] : by_time) {
        steps.emplace_back(std::stod(t), &samples);
    }
    std::sort(steps.begin(), steps.end(), [](const auto& a, const auto& b) { return a.first < b.first; });

    const auto limits = limits_of(run_dir);
    struct agent_figures {
        double path = 0;
        double poi_distance_sum = 0;
        std::size_t poi_samples = 0;
        std::size_t outside = 0;
        std::optional<field::vec2> last;
    };
    std::map<std::string, agent_figures> agents;
    double min_distance = std::numeric_limits<double>::infinity();
    double min_time = 0;
    std::pair<std::string, std::string> min_pair;
    std::size_t encounters = 0;
    std::size_t outside_total = 0;
    for (const auto& [t, samples] : steps) {
        const auto poi = points.find(t);
        for (std::size_t i = 0; i < samples->size(); ++i) {
            const auto& s = (*samples)[i];
            auto& a = agents[s.agent];
            if (a.last) {
                a.path += std::hypot(s.x - a.last->x, s.y - a.last->y);
            }
            a.last = field::vec2{s.x, s.y};
            if (limits && (s.x < limits->x_min || s.x > limits->x_max || s.y < limits->y_min || s.y > limits->y_max)) {
                ++a.outside;
                ++outside_total;
            }
            if (poi != points.end() && !poi->second.empty()) {
                double nearest = std::numeric_limits<double>::infinity();
                for (const auto& p : poi->second) {
                    nearest = std::min(nearest, std::hypot(s.x - p.x, s.y - p.y));
                }
                a.poi_distance_sum += nearest;
                ++a.poi_samples;
            }
            for (std::size_t j = i + 1; j < samples->size(); ++j) {
                const auto& o = (*samples)[j];
                const double d = std::hypot(s.x - o.x, s.y - o.y);
                encounters += d < close_threshold_m ? 1 : 0;
                if (d < min_distance) {
                    min_distance = d;
                    min_time = t;
                    min_pair = {s.agent, o.agent};
                }
            }
        }
    }
    json per_agent = json::object();
    for (const auto& [id, a] : agents) {
        per_agent[id] = {{"path_length_m", a.path},
                         {"mean_distance_to_nearest_poi_m",
                          a.poi_samples > 0 ? json(a.poi_distance_sum / static_cast<double>(a.poi_samples)) : json()},
                         {"steps_outside_limits", a.outside}};
    }
    json out{{"run", run_dir.string()},
             {"agents", agents.size()},
             {"steps", steps.size()},
             {"duration_s", steps.empty() ? 0.0 : steps.back().first - steps.front().first},
             {"close_encounters", {{"threshold_m", close_threshold_m}, {"count", encounters}}},
             {"steps_outside_limits", limits ? json(outside_total) : json()},
             {"per_agent", per_agent}};
    if (std::isfinite(min_distance)) {
        out["min_pairwise_distance"] = {
            {"distance_m", min_distance}, {"time_s", min_time}, {"agents", {min_pair.first, min_pair.second}}};
    } else {
        out["min_pairwise_distance"] = nullptr;
    }
    return out;
}

}  // namespace maf::record
