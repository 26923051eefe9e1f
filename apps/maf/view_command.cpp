// `maf view RUN_DIR`: the viewer's page replaying a recorded run.

#include <fmt/format.h>

#include "commands.hpp"
#include "record/recording.hpp"
#include "viewer/encoding.hpp"
#include "viewer/server.hpp"

namespace maf::cli {

namespace {

using nlohmann::json;

/// The whole recording in the viewer's encoding: every frame's positions aligned with `ids` (an agent
/// missing from a frame keeps its last position).
std::string replay_json(const record::recording& r) {
    std::vector<swarm::vec2> last(r.ids.size());
    std::vector<std::string> last_action(r.ids.size(), "STOP");
    std::vector<bool> seen(r.ids.size(), false);
    for (const auto& f : r.frames) {  // before its first sample an agent shows where it first appears
        for (const auto& s : f.samples) {
            if (!seen[s.agent]) {
                seen[s.agent] = true;
                last[s.agent] = s.position;
            }
        }
    }
    json frames = json::array();
    for (const auto& f : r.frames) {
        for (const auto& s : f.samples) {
            last[s.agent] = s.position;
            last_action[s.agent] = s.action;
        }
        std::string codes;
        for (const auto& a : last_action) {
            codes += viewer::action_digit(a);
        }
        frames.push_back({{"t", f.t}, {"xy", viewer::millimetres(last)}, {"a", codes}});
    }
    json points = json::array();
    for (const auto& [t, p] : r.points) {
        points.push_back({{"t", t}, {"xy", viewer::millimetres(p)}});
    }
    json fields = json::object();
    for (const auto& [agent, f] : r.fields) {
        fields[agent] = f.times;
    }
    return json{{"experiment", r.experiment},
                {"ids", r.ids},
                {"limits", r.limits ? viewer::limits_json(*r.limits) : json(nullptr)},
                {"frames", frames},
                {"poi", points},
                {"fields", fields}}
        .dump();
}

}  // namespace

int view_command(const std::filesystem::path& run_dir, const std::string& host, int port) {
    static_cast<void>(warn_if_unfinished(run_dir));
    const record::recording rec = record::read_recording(run_dir);
    std::string replay = replay_json(rec);
    viewer::routes r;
    r.info = [&] {
        return json{{"mode", "replay"},
                    {"experiment", rec.experiment},
                    {"actions", viewer::action_names()},
                    {"field_agent", rec.fields.empty() ? json(nullptr) : json(rec.fields.begin()->first)}};
    };
    r.replay = [&] { return replay; };
    r.replay_field = [&](const std::string& agent, std::uint64_t k) -> std::optional<std::string> {
        const auto f = rec.fields.find(agent);
        if (f == rec.fields.end() || k >= f->second.times.size()) {
            return std::nullopt;
        }
        int n = 0;
        try {
            const auto data = record::read_npy_frame(f->second.npy, k, n);
            return viewer::field_frame(agent, f->second.times[k], data, n, f->second.actions[k]);
        } catch (const std::out_of_range&) {
            return std::nullopt;  // the csv row was written, the frame not (a killed run)
        }
    };
    viewer::server s({host, port}, std::move(r));
    if (!viewer::is_loopback(host)) {
        fmt::print(stderr, "maf view: listening on {}: anyone who can reach this machine can watch\n", host);
    }
    fmt::print("replaying {} ({} frames of {} agents): open {}\n", run_dir.string(), rec.frames.size(), rec.ids.size(),
               s.url());
    std::fflush(stdout);
    wait_for_stop_signal();
    return 0;
}

}  // namespace maf::cli
