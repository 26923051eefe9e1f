#include "swarm/session.hpp"

#include <map>
#include <random>

#include <fmt/format.h>

#include "maf/config.hpp"
#include "maf/experiment_document.hpp"
#include "maf/swarm/drone.hpp"

namespace maf::swarm {

using nlohmann::json;

json prepare_experiment(json doc, const session_settings& s) {
    if (!doc.is_object()) {
        throw config_error("experiment", "an experiment file holds a JSON object");
    }
    if (!doc.contains("agents")) {
        throw config_error("agents", "the experiment has no agents to fly");
    }
    experiment_document edit(std::move(doc));
    edit.use_only_communicator({{"class_name", "MemoryCommunicator"}})
        .set_clock("virtual")
        .set_duration(s.duration_s)
        .set_seed(s.seed)
        .set_threads(s.threads)
        .clear_out()
        .run_as_threads();
    if (!s.records) {
        edit.drop_log_handlers();
    }
    std::mt19937_64 rng(s.seed);
    std::uniform_real_distribution<double> offset(-s.jitter_m, s.jitter_m);
    edit.each_agent([&](json& agent) {
        json& params = agent["params"];
        json& config = params["config"];
        if (s.jitter_m > 0 && config.contains("initial_position") && config["initial_position"].contains("x")) {
            config["initial_position"]["x"] = config["initial_position"]["x"].get<double>() + offset(rng);
            config["initial_position"]["y"] = config["initial_position"]["y"].get<double>() + offset(rng);
        }
        if (!s.controller || !params.contains("controller")) {
            return;
        }
        if (s.needs_field) {
            config["record_field"] = true;
        } else if (!s.records) {
            config["record_field"] = false;  // pooled values are all the controller needs
        }
        if (!s.records) {
            config["publish_field"] = false;
        }
    });
    if (s.controller) {
        edit.replace_controllers(*s.controller);
    }
    return std::move(edit).take();
}

std::optional<step_rewards> reward_tracker::update(communicator& comm, const std::vector<std::string>& ids) {
    std::map<std::string, vec3, std::less<>> now;
    for (const auto& e : comm.read_all<drone_state>(drones_channel)) {
        now[e.id] = {e.state->x, e.state->y, e.state->z};
    }
    std::vector<vec3> positions;
    positions.reserve(ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i) {
        const auto it = now.find(ids[i]);
        positions.push_back(it != now.end() ? it->second : (i < last_.size() ? last_[i] : vec3{}));
    }
    return update(std::move(positions), comm);
}

std::optional<step_rewards> reward_tracker::update(std::vector<vec3> positions, communicator& comm) {
    world_.points.clear();
    const auto worlds = comm.read_all<world_state>(world_channel);
    if (!worlds.empty()) {
        const auto& first = *worlds.front().state;
        const auto& l = first.space_limit;
        world_.spatial = first.heights.has_value();
        world_.arena = {l.x_min,
                        l.x_max,
                        l.y_min,
                        l.y_max,
                        first.heights ? first.heights->z_min : 0.0,
                        first.heights ? first.heights->z_max : 0.0};
    }
    for (const auto& w : worlds) {
        const auto& s = *w.state;
        for (std::size_t k = 0; k < s.points_of_interest.size(); ++k) {
            const bool has_z = world_.spatial && s.heights && k < s.heights->points_z.size();
            world_.points.push_back(
                {s.points_of_interest[k].x, s.points_of_interest[k].y, has_z ? s.heights->points_z[k] : 0.0});
        }
    }
    std::optional<step_rewards> out;
    if (started_ && last_.size() == positions.size()) {
        std::vector<drone_step> steps;
        steps.reserve(positions.size());
        for (std::size_t i = 0; i < positions.size(); ++i) {
            steps.push_back({last_[i], positions[i]});
        }
        out = reward_step(steps, world_, weights_);
    }
    last_ = std::move(positions);
    started_ = true;
    return out;
}

}  // namespace maf::swarm
