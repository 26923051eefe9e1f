#pragma once
// Figures of a recorded swarm run (`maf metrics RUN_DIR`): distances, encounters, limits, paths.

#include <cstddef>
#include <filesystem>
#include <limits>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "maf/swarm/geometry.hpp"

namespace maf::record {

/// The closest pair of agents at one time, and the pairs closer than a threshold.
struct pair_figures {
    double min_distance = std::numeric_limits<double>::infinity();  ///< infinite with fewer than two agents
    std::size_t first = 0;  ///< the closest pair (first < second; ties: the lowest indices)
    std::size_t second = 0;
    std::size_t encounters = 0;  ///< pairs closer than the threshold
};

/// Through a spatial grid: O(N) for a swarm of even density. Equal to `pair_figures_exhaustive`. With `heights`
/// (one per position: a 3D world's), distances are in space; without, in the plane.
[[nodiscard]] pair_figures pair_figures_of(std::span<const swarm::vec2> positions, double threshold,
                                           std::span<const double> heights = {});
/// Every pair: the readable reference of the fast path.
[[nodiscard]] pair_figures pair_figures_exhaustive(std::span<const swarm::vec2> positions, double threshold,
                                                   std::span<const double> heights = {});

/// Reads positions.csv, points_of_interest.csv and config.json of `run_dir` and returns per-run and
/// per-agent figures. `close_threshold_m` sets what counts as a close encounter. In a 3D world (a space_limit
/// with z) distances are in space and the floor and ceiling are limits too; in a 2D world heights do not count.
[[nodiscard]] nlohmann::json run_metrics(const std::filesystem::path& run_dir, double close_threshold_m = 0.3);

/// The swarm's figures of run_metrics' JSON, by name (sweep.csv's columns, maf compare's swarm table):
/// min_pair_distance_m, close_encounters, steps_outside_limits, mean_distance_to_poi_m (the mean over agents
/// of each one's mean distance to its nearest point of interest), mean_path_length_m; NaN where a figure is
/// missing (no points of interest, no walls, an empty JSON).
[[nodiscard]] std::vector<std::pair<std::string, double>> summary_figures(const nlohmann::json& metrics);

}  // namespace maf::record
