#pragma once
// The subcommands of maf. Each `add_*` declares its subcommand and options on `app`; its callback runs the
// command and leaves maf's exit status in `status`. Errors are thrown: config_error (exit 2) or another
// std::exception (exit 1), reported by main.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "maf/registry.hpp"

namespace maf::cli {

/// `maf run`, `maf validate`, `maf plugins` and the hidden `maf worker` of Process workers, with the classes
/// of `reg`.
void add_run_commands(CLI::App& app, registry& reg, int& status);

/// `maf field SCENARIO.json [--reference] [--png FILE]`: the field, its 3x3 pooling and the action, as JSON
/// on stdout; with `png`, also a heatmap (for a file of cases, FILE gets the case number before .png).
void add_field_command(CLI::App& app, int& status);

/// `maf metrics RUN_DIR [--threshold M]`: figures of a recorded run as JSON on stdout.
void add_metrics_command(CLI::App& app, int& status);

/// `maf bench perception [--repetitions N]`: medians of the perception step, as JSON.
/// `maf bench swarm --agents N --ticks T [--decision-only] [--threads K]`: a swarm of hill climbers
/// (2 agents and 1 point of interest per square metre) under the virtual clock, timed, as JSON.
void add_bench_commands(CLI::App& app, registry& reg, int& status);

/// `maf view RUN_DIR [--host H] [--port P]`: serves the viewer's page replaying the run until SIGINT.
void add_view_command(CLI::App& app, int& status);

/// `maf plot RUN_DIR [--out DIR]`: trajectories.png and .svg, and a contact sheet per recorded field.
void add_plot_command(CLI::App& app, int& status);

/// `maf crazyflie-sim --port P [--count N] [--out DIR] [faults]`: virtual Crazyflies until SIGINT.
void add_crazyflie_sim_command(CLI::App& app, int& status);

/// Handles SIGINT and SIGTERM from now on by recording the signal (see `received_signal`).
void install_signal_handlers();
/// The signal that arrived (0: none yet), set by the handlers: the one piece of process-wide state that
/// POSIX signal delivery requires.
[[nodiscard]] const std::atomic<int>& received_signal();
/// Returns once SIGINT or SIGTERM arrived: for the commands that serve until stopped.
void wait_for_stop_signal();

}  // namespace maf::cli
