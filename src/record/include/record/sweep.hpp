#pragma once
// Parameter sweeps (`maf sweep`, docs/sweeps.md): the runs a sweep file asks for, the experiment of each,
// and the table and plot of their figures. Running them is the command's part.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace maf::record {

/// One varied parameter: a JSON path into the experiment ("agents[0].params.config.delay"; "[*]" means every
/// element of an array) and its values.
struct sweep_parameter {
    std::string path;
    std::vector<nlohmann::json> values;
};

struct sweep_spec {
    std::string name;                         ///< the sweep file's stem
    std::filesystem::path experiment;         ///< the experiment file (relative to the sweep file's folder)
    nlohmann::json document;                  ///< its contents
    std::vector<sweep_parameter> parameters;  ///< in the file's order
    /// The combinations to run (values in the order of `parameters`): the full grid, or the file's list.
    std::vector<std::vector<nlohmann::json>> combinations;
    std::vector<std::uint64_t> seeds;  ///< every combination runs once per seed
    std::string clock = "virtual";
    std::optional<double> duration_s;
    double threshold_m = 0.3;  ///< maf metrics' close-encounter threshold
};

/// Reads and checks a sweep file; throws config_error naming the JSON path of a mistake (an experiment path
/// a parameter does not reach included).
[[nodiscard]] sweep_spec read_sweep(const std::filesystem::path& file);

/// One run of a sweep.
struct sweep_run {
    std::size_t combination;  ///< index into sweep_spec::combinations
    std::uint64_t seed;
    std::string name;  ///< its run directory's name: "c<combination>-s<seed>"
};

/// Every run, combination by combination, seed by seed.
[[nodiscard]] std::vector<sweep_run> sweep_runs(const sweep_spec& s);

/// The experiment of combination `k`: the document with each parameter set (and the run's clock and
/// duration). Throws config_error when a path does not reach an existing key.
[[nodiscard]] nlohmann::json sweep_experiment(const sweep_spec& s, std::size_t k);

/// Sets the value at `path` ("a[0].b", "a[*].b") in `doc`; the key must exist. Throws config_error.
void set_json_path(nlohmann::json& doc, std::string_view path, const nlohmann::json& value);

/// What a finished (or failed) run gave: `metrics` is run_metrics' JSON, null for a failed run.
struct sweep_result {
    sweep_run run;
    bool ok = false;
    std::string error;  ///< why it failed
    double wall_s = 0;
    nlohmann::json metrics;
    bool interrupted = false;  ///< not ok because the sweep was stopped (Ctrl-C) while it ran: run again on resume
};

/// sweep.csv: a row per run (run, the parameters, seed, status, wall_s, the summary figures of maf metrics).
void write_sweep_csv(const std::filesystem::path& file, const sweep_spec& s, const std::vector<sweep_result>& results);
/// sweep.png: each figure against each varied parameter, the mean over seeds (and the other parameters)
/// with its range.
void write_sweep_plot(const std::filesystem::path& file, const sweep_spec& s, const std::vector<sweep_result>& results);

}  // namespace maf::record
