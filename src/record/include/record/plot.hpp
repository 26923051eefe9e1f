#pragma once
// Figures of a recorded run (`maf plot`): trajectories like the paper's, and contact sheets of fields.

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "record/recording.hpp"

namespace maf::record {

/// Writes trajectories.png and trajectories.svg (up to 10,000 agents; beyond, it is skipped) into `out`, for a run
/// whose drones changed height trajectories_3d.png (an isometric view and the three projections) and, for each
/// agent with recorded fields, fields_<file_stem(id)>.png (a 3D drone's: their central planes); returns what it wrote:
/// {"files": [...], "width", "height", "legend": [{"agent", "colour": "#rrggbb"}], "skipped": [{"file", "reason"}]},
/// the field records it could not read (a corrupt .npy costs its own figure only). Memory follows the figure, not the
/// length of the run.
[[nodiscard]] nlohmann::json plot_run(const recording& r, const std::filesystem::path& out);

/// Writes the trajectories of `r` (as in trajectories.png) to `file`.
void write_trajectories(const recording& r, const std::filesystem::path& file);

/// One line of a chart: its name (the legend) and its points, with a range around each when `low` and
/// `high` are given (a sweep's spread over seeds).
struct series {
    std::string name;
    std::vector<double> x;
    std::vector<double> y;
    std::vector<double> low{};   ///< empty, or one per point
    std::vector<double> high{};  ///< empty, or one per point
};

/// Writes `file` (PNG): `lines` against a common x axis, one panel per line (learning curves: reward,
/// loss, agreement), each with its own y scale. Non-finite points are skipped.
void write_line_charts(const std::filesystem::path& file, const std::string& title, const std::string& x_label,
                       const std::vector<series>& lines);

}  // namespace maf::record
