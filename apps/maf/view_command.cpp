// `maf view RUN_DIR`: the viewer's page replaying a recorded run.

#include <fmt/format.h>

#include "commands.hpp"
#include "record/recording.hpp"
#include "viewer/encoding.hpp"
#include "viewer/server.hpp"

namespace maf::cli {

namespace {

using nlohmann::json;

/// The environment's walls (and a 3D world's floor and ceiling), or null.
json limits_of(const record::recording& r) {
    if (!r.limits) {
        return nullptr;
    }
    const auto& l = *r.limits;
    return r.floor_and_ceiling ? viewer::limits_json(swarm::box{l.x_min, l.x_max, l.y_min, l.y_max,
                                                                (*r.floor_and_ceiling)[0], (*r.floor_and_ceiling)[1]})
                               : viewer::limits_json(l);
}

/// The whole recording in the viewer's encoding: every frame's positions aligned with `ids` (an agent
/// missing from a frame keeps its last position). The records are read a frame at a time: memory holds the
/// replay and one frame.
std::string replay_json(const record::recording& r) {
    const bool spatial = r.floor_and_ceiling.has_value();  // a 3D world's frames carry heights too
    std::vector<swarm::vec2> last(r.ids.size());
    std::vector<double> last_z(r.ids.size(), 0.0);
    std::vector<char> last_action(r.ids.size(), viewer::action_digit("STOP"));
    std::vector<bool> seen(r.ids.size(), false);
    record::for_each_frame(r, [&](const record::frame& f) {  // before its first sample an agent shows where
        for (const auto& s : f.samples) {                    // it first appears
            if (!seen[s.agent]) {
                seen[s.agent] = true;
                last[s.agent] = s.position;
                last_z[s.agent] = s.z;
            }
        }
    });
    // Each frame is written out as it is read, so the memory of the replay is its text.
    std::string frames = "[";
    record::for_each_frame(r, [&](const record::frame& f) {
        for (const auto& s : f.samples) {
            last[s.agent] = s.position;
            last_z[s.agent] = s.z;
            last_action[s.agent] = viewer::action_digit(s.action);
        }
        json frame{
            {"t", f.t}, {"xy", viewer::millimetres(last)}, {"a", std::string(last_action.begin(), last_action.end())}};
        if (spatial) {
            frame["z"] = viewer::millimetres(last_z);
        }
        frames += frame.dump();
        frames += ',';
    });
    if (frames.size() > 1) {
        frames.pop_back();
    }
    frames += ']';
    json points = json::array();
    record::points_reader poi(r);
    while (auto p = poi.next()) {
        json at{{"t", p->first}, {"xy", viewer::millimetres(p->second)}};
        if (spatial) {
            std::vector<double> z(poi.heights().begin(), poi.heights().end());
            z.resize(p->second.size(), 0.0);
            at["z"] = viewer::millimetres(z);
        }
        points.push_back(std::move(at));
    }
    json fields = json::object();
    for (const auto& [agent, f] : r.fields) {
        fields[agent] = f.times;
    }
    std::string replay = json{
        {"experiment", r.experiment},
        {"ids", r.ids},
        {"limits", limits_of(r)},
        {"poi", points},
        {"fields", fields}}.dump();
    replay.pop_back();  // the closing brace: the frames go in last
    return replay + ",\"frames\":" + frames + "}";
}

}  // namespace

int view_command(const std::filesystem::path& run_dir, const std::string& host, int port) {
    static_cast<void>(warn_if_unfinished(run_dir));
    const record::recording rec = record::read_recording(run_dir);
    const auto replay = std::make_shared<const std::string>(replay_json(rec));
    viewer::routes r;
    r.info = [&] {
        return json{{"mode", "replay"},
                    {"experiment", rec.experiment},
                    {"actions", viewer::action_names()},
                    {"actions_3d", viewer::spatial_action_names()},
                    {"field_agent", rec.fields.empty() ? json(nullptr) : json(rec.fields.begin()->first)}};
    };
    r.replay = replay;
    r.replay_field = [&](const std::string& agent, std::uint64_t k) -> std::optional<std::string> {
        const auto f = rec.fields.find(agent);
        if (f == rec.fields.end() || k >= f->second.times.size()) {
            return std::nullopt;
        }
        int n = 0;
        int dimensions = 2;
        try {
            const auto data = record::read_npy_volume(f->second.npy, k, n, dimensions);
            const double t = f->second.times[k];
            return dimensions == 3 ? viewer::field_frame_3d(agent, t, data, n, f->second.actions[k])
                                   : viewer::field_frame(agent, t, data, n, f->second.actions[k]);
        } catch (const std::out_of_range&) {
            return std::nullopt;  // the csv row was written, the frame not (a killed run)
        }
    };
    viewer::server s({host, port}, std::move(r));
    if (!viewer::is_loopback(host)) {
        fmt::print(stderr, "maf view: listening on {}: anyone who can reach this machine can watch\n", host);
    }
    fmt::print("replaying {} ({} frames of {} agents): open {}\n", run_dir.string(), rec.frame_count, rec.ids.size(),
               s.url());
    std::fflush(stdout);
    wait_for_stop_signal();
    return 0;
}

}  // namespace maf::cli
