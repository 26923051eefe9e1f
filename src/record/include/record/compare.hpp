#pragma once
// The gap between two runs of one experiment (`maf compare`): simulation against flight, two simulators,
// two seeds, or the virtual Crazyflies' true states against what the drones reported.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maf/swarm/geometry.hpp"
#include "record/recording.hpp"

namespace maf::record {

/// One agent's positions in time order.
struct track {
    std::vector<double> t;
    std::vector<swarm::vec2> p;
};
using tracks = std::map<std::string, track, std::less<>>;

/// The agents' tracks of a recording, by id.
[[nodiscard]] tracks tracks_of(const recording& r);
/// The true states the virtual Crazyflies wrote (crazyflie_sim.csv: time_s,uri,x,y,...), by URI.
[[nodiscard]] tracks read_sim_tracks(const std::filesystem::path& file);

/// The time offset of `b` against `a` that best aligns them: the lag L (|L| <= max_offset_s, in steps of a
/// quarter of a's sampling interval) that maximises the cross-correlation of a(t) and b(t + L), summed over
/// the agents they share. 0 when they share no agent.
[[nodiscard]] double estimate_offset(const tracks& a, const tracks& b, double max_offset_s);

/// Per shared agent, with b shifted by `offset_s` and sampled at a's times (linear interpolation, within
/// b's span): position RMSE, largest error, dynamic time warping distance (mean cost per step of the best
/// warping) and discrete Frechet distance, in metres. Runs longer than 4,000 samples are subsampled for the
/// last two.
[[nodiscard]] nlohmann::json compare_tracks(const tracks& a, const tracks& b, double offset_s);

/// Discrete Frechet distance and DTW (mean cost per step) between two polylines: the readable O(n m) dynamic
/// programs.
[[nodiscard]] double frechet_distance(const std::vector<swarm::vec2>& a, const std::vector<swarm::vec2>& b);
[[nodiscard]] double dtw_distance(const std::vector<swarm::vec2>& a, const std::vector<swarm::vec2>& b);

/// Everything `maf compare A B` reports: the offset, the per-agent figures and their means, the agents only
/// one side has, and (when both are run directories) the swarm figures of maf metrics side by side. Agents
/// are matched by id; `pairs` maps ids of A to ids of B where they differ (a VirtualDrone2D "A" flown as the
/// CFDrone2D "udp://127.0.0.1:19850"). `plot`, if not empty, gets an overlay of both runs' trajectories.
[[nodiscard]] nlohmann::json compare_runs(const std::filesystem::path& a, const std::filesystem::path& b,
                                          double max_offset_s, const std::map<std::string, std::string>& pairs,
                                          const std::filesystem::path& plot);

}  // namespace maf::record
