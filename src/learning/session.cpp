#include "session.hpp"

#include <map>
#include <random>

#include <fmt/format.h>

#include "maf/config.hpp"
#include "maf/swarm/drone.hpp"

namespace maf::learning {

json prepare_experiment(json doc, const session_settings& s) {
    if (!doc.is_object()) {
        throw config_error("experiment", "an experiment file holds a JSON object");
    }
    doc["communicators"] = json::array({{{"class_name", "MemoryCommunicator"}}});
    json& run = doc["run"];
    if (!run.is_object()) {
        run = json::object();
    }
    run["clock"] = "virtual";
    run["duration"] = s.duration_s;
    run["seed"] = s.seed;
    run["threads"] = s.threads;
    run.erase("out");
    if (!s.records) {
        doc.erase("log_handlers");
    }
    std::mt19937_64 rng(s.seed);
    std::uniform_real_distribution<double> offset(-s.jitter_m, s.jitter_m);
    for (const char* group : {"agents", "environments", "log_handlers"}) {
        if (!doc.contains(group)) {
            continue;
        }
        for (auto& entry : doc[group]) {
            entry["worker"] = "Thread";
            entry.erase("communicator");
        }
    }
    if (!doc.contains("agents")) {
        throw config_error("agents", "the experiment has no agents to fly");
    }
    for (auto& agent : doc["agents"]) {
        json& params = agent["params"];
        json& config = params["config"];
        if (s.jitter_m > 0 && config.contains("initial_position") && config["initial_position"].contains("x")) {
            config["initial_position"]["x"] = config["initial_position"]["x"].get<double>() + offset(rng);
            config["initial_position"]["y"] = config["initial_position"]["y"].get<double>() + offset(rng);
        }
        if (!s.model || !params.contains("controller")) {
            continue;
        }
        json c{{"model", s.model->string()},
               {"input", s.input.what == input_spec::kind::pooled ? "pooled" : "field"},
               {"epsilon", s.epsilon}};
        if (s.input.what == input_spec::kind::field) {
            c["frames"] = s.input.frames;
            config["record_field"] = true;
        } else if (!s.records) {
            config["record_field"] = false;  // pooled values are all the network needs
        }
        if (!s.records) {
            config["publish_field"] = false;
        }
        params["controller"] = {{"class_name", "DQNController"}, {"params", {{"config", c}}}};
    }
    return doc;
}

std::optional<swarm::step_rewards> reward_tracker::update(communicator& comm, const std::vector<std::string>& ids) {
    std::map<std::string, swarm::vec2, std::less<>> now;
    for (const auto& e : comm.read_all<swarm::drone_state>(swarm::drones_channel)) {
        now[e.id] = {e.state->x, e.state->y};
    }
    std::vector<swarm::vec2> points;
    swarm::limits arena;
    const auto worlds = comm.read_all<swarm::world_state>(swarm::world_channel);
    if (!worlds.empty()) {
        arena = worlds.front().state->space_limit;
    }
    for (const auto& w : worlds) {
        points.insert(points.end(), w.state->points_of_interest.begin(), w.state->points_of_interest.end());
    }
    std::vector<swarm::vec2> positions;
    positions.reserve(ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i) {
        const auto it = now.find(ids[i]);
        positions.push_back(it != now.end() ? it->second : (i < last_.size() ? last_[i] : swarm::vec2{}));
    }
    std::optional<swarm::step_rewards> out;
    if (started_ && last_.size() == positions.size()) {
        std::vector<swarm::drone_step> steps;
        steps.reserve(ids.size());
        for (std::size_t i = 0; i < ids.size(); ++i) {
            steps.push_back({last_[i], positions[i]});
        }
        out = swarm::reward_step(steps, points, arena, weights_);
    }
    last_ = std::move(positions);
    started_ = true;
    return out;
}

}  // namespace maf::learning
