#pragma once
// Figures of a recorded run (`maf plot`): trajectories like the paper's, and contact sheets of fields.

#include <filesystem>

#include <nlohmann/json.hpp>

#include "record/recording.hpp"

namespace maf::record {

/// Writes trajectories.png and trajectories.svg into `out` and, for each agent with recorded fields,
/// fields_<id>.png; returns what it wrote: {"files": [...], "width", "height", "legend": [{"agent",
/// "colour": "#rrggbb"}]}.
[[nodiscard]] nlohmann::json plot_run(const recording& r, const std::filesystem::path& out);

}  // namespace maf::record
