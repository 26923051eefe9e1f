#include "record/metrics.hpp"

#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include <fmt/format.h>

#include "maf/swarm/geometry.hpp"
#include "record/recording.hpp"

namespace maf::record {

using nlohmann::json;

json run_metrics(const std::filesystem::path& run_dir, double close_threshold_m) {
    const recording rec = read_recording(run_dir);
    const auto& limits = rec.limits;
    struct agent_figures {
        double path = 0;
        double poi_distance_sum = 0;
        std::size_t poi_samples = 0;
        std::size_t outside = 0;
        std::optional<swarm::vec2> last;
    };
    std::map<std::string, agent_figures> agents;
    double min_distance = std::numeric_limits<double>::infinity();
    double min_time = 0;
    std::pair<std::string, std::string> min_pair;
    std::size_t encounters = 0;
    std::size_t outside_total = 0;
    std::size_t poi_index = 0;
    for (const auto& [t, samples] : rec.frames) {
        while (poi_index + 1 < rec.points.size() && rec.points[poi_index + 1].first <= t) {
            ++poi_index;
        }
        const std::vector<swarm::vec2>* poi =
            poi_index < rec.points.size() && rec.points[poi_index].first <= t ? &rec.points[poi_index].second : nullptr;
        for (std::size_t i = 0; i < samples.size(); ++i) {
            const auto& s = samples[i].position;
            const std::string& id = rec.ids[samples[i].agent];
            auto& a = agents[id];
            if (a.last) {
                a.path += std::hypot(s.x - a.last->x, s.y - a.last->y);
            }
            a.last = s;
            if (limits && (s.x < limits->x_min || s.x > limits->x_max || s.y < limits->y_min || s.y > limits->y_max)) {
                ++a.outside;
                ++outside_total;
            }
            if (poi != nullptr && !poi->empty()) {
                double nearest = std::numeric_limits<double>::infinity();
                for (const auto& p : *poi) {
                    nearest = std::min(nearest, std::hypot(s.x - p.x, s.y - p.y));
                }
                a.poi_distance_sum += nearest;
                ++a.poi_samples;
            }
            for (std::size_t j = i + 1; j < samples.size(); ++j) {
                const auto& o = samples[j].position;
                const double d = std::hypot(s.x - o.x, s.y - o.y);
                encounters += d < close_threshold_m ? 1 : 0;
                if (d < min_distance) {
                    min_distance = d;
                    min_time = t;
                    min_pair = {id, rec.ids[samples[j].agent]};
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
             {"steps", rec.frames.size()},
             {"duration_s", rec.frames.empty() ? 0.0 : rec.frames.back().t - rec.frames.front().t},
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
