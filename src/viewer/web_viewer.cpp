#include "viewer/web_viewer.hpp"

#include <algorithm>
#include <fstream>

#include <fmt/format.h>

#include "maf/status.hpp"
#include "maf/swarm/drone.hpp"
#include "swarm/keyboard.hpp"
#include "viewer/encoding.hpp"

namespace maf::viewer {

maf::config_keys web_viewer::config_keys() {
    return {
        key_of<std::string>("host", "127.0.0.1", "the address it serves on; other than loopback, anyone can connect"),
        key_of<int>("port", 8080, "its port (0: any free one, printed at start)"),
        described_key("field_agent_id", "a string", "the first drone", "the agent whose field the page shows"),
    };
}

web_viewer::web_viewer(component_args& args) {
    auto& c = args.config;
    options_.host = c.optional<std::string>("host", "127.0.0.1");
    options_.port = c.optional<int>("port", 8080);
    c.check(options_.port >= 0 && options_.port <= 65535, "port",
            fmt::format("expected 0 to 65535, found {}", options_.port));
    field_agent_ = c.maybe<std::string>("field_agent_id");
}

void web_viewer::init(context& ctx) {
    experiment_ = ctx.experiment();
    if (!is_loopback(options_.host)) {
        ctx.log().warn(
            "WebViewer listens on {}: anyone who can reach this machine can watch the run, "
            "drive its keyboard agents and stop it",
            options_.host);
    }
    routes r;
    r.info = [this] { return info(); };
    r.key = [this](const std::string& agent, const std::string& action) { return key(agent, action); };
    r.stop = [&services = ctx.services()] { services.emergency().pull("the viewer's stop button"); };
    server_ = std::make_unique<server>(options_, std::move(r));
    ctx.log().info("WebViewer: open {} in a browser", server_->url());
    context::print(fmt::format("viewer: {}", server_->url()));
}

json web_viewer::info() const {
    const std::lock_guard lock(mutex_);
    return {{"mode", "live"},
            {"experiment", experiment_},
            {"actions", action_names()},
            {"actions_3d", spatial_action_names()},
            {"field_agent", field_agent_ ? json(*field_agent_) : json(nullptr)}};
}

std::optional<refusal> web_viewer::key(const std::string& agent, const std::string& action) {
    const auto known = viewer_actions();
    if (std::find(known.begin(), known.end(), action) == known.end()) {
        return refusal{400, fmt::format("unknown action \"{}\"", action)};
    }
    const std::lock_guard lock(mutex_);
    if (!keyboard_agents_.contains(agent)) {
        return refusal{404, fmt::format("no KeyboardController drives agent \"{}\"", agent)};
    }
    constexpr std::size_t queued_at_most = 64;  // a flood of keys between two steps keeps the latest
    if (keys_.size() >= queued_at_most) {
        keys_.erase(keys_.begin());
    }
    keys_.emplace_back(agent, action);
    return std::nullopt;
}

void web_viewer::step(context& ctx, const tick& t) {
    publish(ctx, t, true);
}

void web_viewer::shutdown(context& ctx) {
    if (server_) {
        publish(ctx, last_, false);
        server_->stop();
    }
}

void web_viewer::publish(context& ctx, const tick& t, bool running) {
    last_ = t;
    auto& comm = ctx.comm();
    std::vector<std::pair<std::string, std::string>> keys;
    {
        const std::lock_guard lock(mutex_);
        keys.swap(keys_);
    }
    for (const auto& [agent, action] : keys) {
        comm.publish(swarm::keys_channel, agent, swarm::keyboard_command{action, ++key_sequence_});
    }

    const auto drones = comm.read_all<swarm::drone_state>(swarm::drones_channel);
    bool same_ids = drones.size() == ids_.size();
    for (std::size_t i = 0; same_ids && i < drones.size(); ++i) {
        same_ids = drones[i].id == ids_[i];
    }
    if (!same_ids) {
        ids_.clear();
        for (const auto& d : drones) {
            ids_.push_back(d.id);
        }
        ++ids_revision_;
    }
    std::vector<swarm::vec2> positions;
    std::vector<double> heights;
    std::string actions;
    for (const auto& d : drones) {
        positions.push_back({d.state->x, d.state->y});
        heights.push_back(d.state->z);
        actions += action_digit(d.state->action);
    }
    std::vector<swarm::vec2> points;
    std::vector<double> points_z;
    json limits = nullptr;
    bool spatial = false;  // a world with heights: the page draws the run in 3D
    for (const auto& w : comm.read_all<swarm::world_state>(swarm::world_channel)) {
        const auto& world = *w.state;
        points.insert(points.end(), world.points_of_interest.begin(), world.points_of_interest.end());
        const auto& l = world.space_limit;
        if (world.heights) {
            spatial = true;
            limits =
                limits_json(swarm::box{l.x_min, l.x_max, l.y_min, l.y_max, world.heights->z_min, world.heights->z_max});
            points_z.insert(points_z.end(), world.heights->points_z.begin(), world.heights->points_z.end());
        } else {
            limits = limits_json(l);
        }
        points_z.resize(points.size(), 0.0);  // a 2D world's points, or one without its height, sit on z = 0
    }
    // The root's status and its Process workers', as one.
    json status = nullptr;
    run_status all;
    for (const auto& s : comm.read_all<run_status>(status_channel)) {
        all.experiment = s.state->experiment;
        all.running = status.is_null() ? s.state->running : all.running || s.state->running;
        all.wall_s = std::max(all.wall_s, s.state->wall_s);
        all.components += s.state->components;
        all.steps += s.state->steps;
        all.overruns += s.state->overruns;
        status = all;
    }
    json keyboard = json::array();
    std::set<std::string> bound;
    for (const auto& b : comm.read_all<swarm::keyboard_binding>(swarm::keyboard_channel)) {
        keyboard.push_back({{"agent", b.state->agent_id}, {"hold_to_move", b.state->hold_to_move}});
        bound.insert(b.state->agent_id);
    }
    {
        const std::lock_guard lock(mutex_);
        keyboard_agents_ = std::move(bound);
    }
    json frame{{"t", t.seconds()}, {"running", running},         {"xy", millimetres(positions)},
               {"a", actions},     {"poi", millimetres(points)}, {"limits", limits},
               {"status", status}, {"keyboard", keyboard},       {"ids_revision", ids_revision_}};
    if (spatial) {  // a 2D run's frames stay as they were
        frame["z"] = millimetres(heights);
        frame["poiz"] = millimetres(points_z);
    }
    server_->publish_frame(frame.dump(), json(ids_).dump(), ids_revision_);

    for (const auto& agent : server_->watched_fields()) {
        const auto d = comm.read<swarm::drone_state>(swarm::drones_channel, agent);
        if (d && !d->field.empty()) {
            const int n = static_cast<int>(swarm::field_side(d->field.size(), d->field_dimensions));
            server_->publish_field(agent, d->field_dimensions == 3
                                              ? field_frame_3d(agent, t.seconds(), d->field, n, d->action)
                                              : field_frame(agent, t.seconds(), d->field, n, d->action));
        } else {
            const char* why = d ? "this agent does not publish its field (publish_field is false)" : "no such agent";
            server_->publish_field(agent, json{{"agent", agent}, {"t", t.seconds()}, {"unavailable", why}}.dump());
        }
    }
}

void register_classes(registry& r) {
    r.add<web_viewer>("WebViewer", "shows the run live in a browser; drives KeyboardController agents");
}

}  // namespace maf::viewer
