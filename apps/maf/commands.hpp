#pragma once
// Subcommands of maf beyond run/validate/plugins, each taking its parsed options.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace maf::cli {

/// `maf field SCENARIO.json [--reference] [--png FILE]`: the field, its 3x3 pooling and the action, as JSON
/// on stdout; with `png`, also a heatmap (for a file of cases, FILE gets the case number before .png).
int field_command(const std::filesystem::path& scenario, bool reference, const std::filesystem::path& png);

/// `maf metrics RUN_DIR [--threshold M]`: figures of a recorded run as JSON on stdout.
int metrics_command(const std::filesystem::path& run_dir, double threshold);

/// `maf bench perception [--repetitions N]`: medians of the perception step, as JSON.
int bench_perception(int repetitions);

/// `maf bench swarm --agents N --ticks T [--decision-only] [--threads K]`: a swarm of hill climbers
/// (2 agents and 1 point of interest per square metre) under the virtual clock, timed, as JSON.
int bench_swarm(unsigned agents, unsigned ticks, bool decision_only, unsigned threads);

/// `maf view RUN_DIR [--host H] [--port P]`: serves the viewer's page replaying the run until SIGINT.
int view_command(const std::filesystem::path& run_dir, const std::string& host, int port,
                 const std::atomic<int>& received_signal);

/// `maf plot RUN_DIR [--out DIR]`: trajectories.png and .svg, and a contact sheet per recorded field.
int plot_command(const std::filesystem::path& run_dir, const std::filesystem::path& out);

/// Returns once `received_signal` (set by maf's SIGINT and SIGTERM handler) is set: for the commands that
/// serve until stopped.
void wait_for_stop_signal(const std::atomic<int>& received_signal);

struct crazyflie_sim_options {
    int port = 19850;
    unsigned count = 1;
    std::filesystem::path out = ".";
    double loss = 0;
    double latency_ms = 0;
    std::vector<std::size_t> without_deck;
};
/// `maf crazyflie-sim --port P [--count N] [--out DIR] [faults]`: virtual Crazyflies until SIGINT.
int crazyflie_sim_command(const crazyflie_sim_options& options, const std::atomic<int>& received_signal);

}  // namespace maf::cli
