#pragma once
// Figures of a recorded swarm run (`maf metrics RUN_DIR`): distances, encounters, limits, paths.

#include <filesystem>

#include <nlohmann/json.hpp>

namespace maf::record {

/// Reads positions.csv, points_of_interest.csv and config.json of `run_dir` and returns per-run and
/// per-agent figures. `close_threshold_m` sets what counts as a close encounter.
[[nodiscard]] nlohmann::json run_metrics(const std::filesystem::path& run_dir, double close_threshold_m = 0.3);

}  // namespace maf::record
