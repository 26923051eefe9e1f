#include "record/loggers.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "maf/csv.hpp"
#include "maf/registry.hpp"
#include "maf/swarm/drone.hpp"
#include "record/recording.hpp"

namespace maf::record {

namespace {

record_file open_csv(const std::filesystem::path& file, std::string_view header) {
    record_file out(file);
    out.append(fmt::format("{}\n", header));
    return out;
}

}  // namespace

namespace {

config_key reference_dir_key() {
    return key_of<std::string>("experiment_dir", "", "accepted for the reference's files; the run directory is maf's");
}

}  // namespace

maf::config_keys position_logger::config_keys() {
    return {reference_dir_key()};
}

position_logger::position_logger(component_args& args) {
    static_cast<void>(args.config.optional<std::string>("experiment_dir", ""));  // the reference's key
}

void position_logger::init(context& ctx) {
    positions_.emplace(open_csv(ctx.run_dir() / "positions.csv", "time_s,agent_id,x,y,z,action"));
    points_file_ = ctx.run_dir() / "points_of_interest.csv";
}

void position_logger::shutdown(context& ctx) {
    static_cast<void>(ctx);
    if (!points_) {  // no environment ever published: the file as a 2D world's, with its header only
        points_.emplace(open_csv(points_file_, points_header));
    }
}

void position_logger::step(context& ctx, const tick& t) {
    std::string rows;
    std::string velocities;
    for (const auto& e : ctx.comm().read_all<swarm::drone_state>(swarm::drones_channel)) {
        const auto& s = *e.state;
        rows +=
            fmt::format("{:.3f},{},{:.6f},{:.6f},{:.6f},{}\n", t.seconds(), csv_field(e.id), s.x, s.y, s.z, s.action);
        if (s.velocity) {
            velocities += fmt::format("{:.3f},{},{:.6f},{:.6f},{:.6f}\n", t.seconds(), csv_field(e.id), s.velocity->x,
                                      s.velocity->y, s.velocity->z);
        }
    }
    positions_->append(rows);
    if (!velocities.empty()) {  // only a run with drones that steer has the file
        if (!velocities_) {
            velocities_.emplace(open_csv(ctx.run_dir() / "velocities.csv", "time_s,agent_id,vx,vy,vz"));
        }
        velocities_->append(velocities);
    }
    rows.clear();
    std::size_t index = 0;
    const auto worlds = ctx.comm().read_all<swarm::world_state>(swarm::world_channel);
    if (!points_ && !worlds.empty()) {
        // The first world seen says whether the points have heights: a 3D world's file has a z column.
        spatial_ =
            std::any_of(worlds.begin(), worlds.end(), [](const auto& w) { return w.state->heights.has_value(); });
        points_.emplace(open_csv(points_file_, spatial_ ? points_header_3d : points_header));
    }
    for (const auto& w : worlds) {
        const auto& heights = w.state->heights;
        for (std::size_t k = 0; k < w.state->points_of_interest.size(); ++k) {
            const auto& p = w.state->points_of_interest[k];
            if (spatial_) {
                const double z = heights && k < heights->points_z.size() ? heights->points_z[k] : 0.0;
                rows += fmt::format("{:.3f},{},{:.6f},{:.6f},{:.6f}\n", t.seconds(), index++, p.x, p.y, z);
            } else {
                rows += fmt::format("{:.3f},{},{:.6f},{:.6f}\n", t.seconds(), index++, p.x, p.y);
            }
        }
    }
    if (points_) {
        points_->append(rows);
    }
}

maf::config_keys field_state_logger::config_keys() {
    return {required_key<std::string>("agent_id", "the agent whose fields it records"), reference_dir_key()};
}

field_state_logger::field_state_logger(component_args& args)
    : agent_id_(args.config.required<std::string>("agent_id")) {
    static_cast<void>(args.config.optional<std::string>("experiment_dir", ""));
}

void field_state_logger::init(context& ctx) {
    const auto dir = ctx.run_dir() / "fields";
    std::filesystem::create_directories(dir);
    index_.emplace(open_csv(dir / (file_stem(agent_id_) + ".csv"), "frame,time_s,action"));
}

void field_state_logger::step(context& ctx, const tick& t) {
    const auto s = ctx.comm().read<swarm::drone_state>(swarm::drones_channel, agent_id_);
    if (!s || s->field.empty()) {
        return;
    }
    if (!frames_) {
        // A 2D drone's frames are n x n, a 3D drone's n x n x n ([z][y][x]).
        const bool cube = s->field_dimensions == 3;
        const auto n = swarm::field_side(s->field.size(), s->field_dimensions);
        frames_ =
            std::make_unique<npy_writer>(ctx.run_dir() / "fields" / (file_stem(agent_id_) + ".npy"),
                                         cube ? std::vector<std::size_t>{n, n, n} : std::vector<std::size_t>{n, n});
    }
    const auto frame = frames_->frames();
    frames_->append(s->field);
    try {
        index_->append(fmt::format("{},{:.3f},{}\n", frame, t.seconds(), s->action));
    } catch (const record_error&) {
        frames_->truncate(frame);  // the .npy and its index keep the same frames
        throw;
    }
}

void field_state_logger::shutdown(context& ctx) {
    if (!frames_) {
        // A typo in agent_id, or an agent that keeps its field to itself, would otherwise pass unnoticed.
        ctx.log().warn(
            "{} recorded no field: agent \"{}\" never published one (check agent_id, and that the "
            "agent's publish_field is true)",
            ctx.name(), agent_id_);
    }
}

void register_classes(registry& r) {
    r.add<position_logger>("PositionLogger", "records every drone's position and the points of interest as CSV");
    r.add<field_state_logger>("FieldStateLogger", "records one agent's fields as .npy frames with a CSV index");
}

}  // namespace maf::record
