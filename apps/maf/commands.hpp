#pragma once
// The subcommands of maf, each taking its parsed options (main.cpp declares them on the command line).
// Errors are thrown: config_error (exit 2) or another std::exception (exit 1), reported by main.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "builtins.hpp"
#include "learning/train.hpp"
#include "maf/registry.hpp"
#include "runtime/experiment.hpp"

namespace maf::cli {

/// Where `maf run --viewer` adds a WebViewer, unless the experiment has one.
struct viewer_request {
    bool wanted = false;
    std::string host = "127.0.0.1";
    int port = 8080;
};

/// Reads and checks an experiment file (`maf run`, `validate`, `plugins --config`), with a WebViewer added
/// when `viewer.wanted`.
[[nodiscard]] experiment load(const std::string& file, run_overrides overrides, registry& reg,
                              const viewer_request& viewer = {});

/// `maf plugins`: every class of `reg` by kind, with its description and origin.
int print_plugins(const registry& reg);
/// `maf plugins --details [CLASS]`: the config keys of one class (by name, of any kind), or of every class
/// without a name; 2 when no class has that name.
int print_class_details(const registry& reg, const std::optional<std::string>& name);

/// `maf field SCENARIO.json [--reference] [--png FILE]`: the field, its 3x3 pooling and the action, as JSON
/// on stdout; with `png`, also a heatmap (for a file of cases, FILE gets the case number before .png).
int field_command(const std::filesystem::path& scenario, bool reference, const std::filesystem::path& png);

/// `maf metrics RUN_DIR [--threshold M]`: figures of a recorded run as JSON on stdout.
int metrics_command(const std::filesystem::path& run_dir, double threshold);
/// Says on stderr when the run in `run_dir` failed or did not finish, so its records may end early; the reason.
std::optional<std::string> warn_if_unfinished(const std::filesystem::path& run_dir);
/// `maf compare RUN_A RUN_B`: the gap between two runs, as a table or JSON, and an overlay plot.
int compare_command(const std::filesystem::path& a, const std::filesystem::path& b, double max_offset_s,
                    const std::vector<std::string>& pairs, const std::filesystem::path& plot, bool as_json);
/// `maf sweep SWEEP.json`: the runs of a sweep in parallel processes, then sweep.csv and sweep.png.
int sweep_command(const std::filesystem::path& file, std::optional<std::filesystem::path> out, unsigned jobs);

/// `maf bench perception [--repetitions N] [--3d]`: medians of the 2D or 3D perception step, as JSON.
int bench_perception(int repetitions, bool three_d);

/// `maf bench swarm --agents N --ticks T [--decision-only] [--threads K]`: a swarm of hill climbers
/// (2 agents and 1 point of interest per square metre) under the virtual clock, timed, as JSON.
/// What `maf bench swarm` runs.
struct swarm_bench {
    unsigned agents = 1000;
    unsigned ticks = 50;  ///< under the virtual clock
    double seconds = 10;  ///< under the real-time clock
    std::string clock = "virtual";
    bool decision_only = false;
    unsigned threads = 0;
    bool spatial = false;  ///< VirtualDrone3D in a 3D world
    bool blocks = true;    ///< the copies stepped as blocks (docs/kernel.md), or each as a component
    bool compare = false;  ///< both, in alternation
    unsigned repeat = 1;   ///< runs of each, whose median is reported
};
int bench_swarm(registry& reg, const swarm_bench& b);

/// `maf bench distributed`: a real-time swarm on Redis spread over worker processes (shards, or the
/// reference's one process per drone): the share of periods skipped, CPU per drone-step, Redis's CPU share.
struct distributed_bench {
    unsigned agents = 1000;
    unsigned processes = 4;
    double seconds = 10;
    bool decision_only = false;
    bool reference_layout = false;  ///< a process per drone, as the reference runs them
    std::string redis;              ///< HOST:PORT of a server to use; empty: start one
    std::string encoding = "json";
    unsigned threads = 0;  ///< per process
};
int bench_distributed(registry& reg, const distributed_bench& b);

/// A fresh directory under the system's temporary one, for a benchmark's runs.
[[nodiscard]] std::filesystem::path bench_temp_dir();
/// Runs the experiment `config` in this process, its records in `out`, its log at warnings; its exit status.
/// `loaded`, if given, receives its run settings as loaded.
int run_in_process(registry& reg, const nlohmann::json& config, const std::filesystem::path& out,
                   run_settings* loaded = nullptr);

/// `maf bench crazyflies`: CFDrone2D hill climbers against virtual Crazyflies on virtual Crazyradios, in real time:
/// how long until all are airborne (with the tables of contents cached and not), their setpoints' rate and age
/// and their position logs' rate in the air, how long they take to land, and the same with one radio unplugged.
struct crazyflie_bench {
    unsigned drones = 49;
    unsigned radios = 3;
    double loss = 0;
    double seconds = 20;  ///< of flight, from the start of each run
};
int bench_crazyflies(registry& reg, const crazyflie_bench& b);

/// `maf bench dqn [--threads K]`: DQN updates/s, batched inference, and DQN swarms' ticks/s, as JSON.
int bench_dqn(registry& reg, learning_library& learning, unsigned threads);
/// `maf bench python`: the cost of a decision in Python, against the same decision in C++.
int bench_python(registry& reg, int repetitions);

/// `maf train TRAINING.json [--out DIR] [--threads K]`: trains and prints the summary as JSON.
int train_command(registry& reg, learning_library& learning, const std::filesystem::path& file,
                  const std::filesystem::path& out, unsigned threads);

/// `maf eval MODEL EXPERIMENT [...]`: the experiment as written beside it flown by MODEL, as a table (or JSON).
int eval_command(registry& reg, learning_library& learning, const std::filesystem::path& model,
                 const std::filesystem::path& experiment, const learning::eval_options& options, bool as_json);

/// `maf view RUN_DIR [--host H] [--port P]`: serves the viewer's page replaying the run until SIGINT.
int view_command(const std::filesystem::path& run_dir, const std::string& host, int port);

/// `maf plot RUN_DIR [--out DIR]`: trajectories.png and .svg, and a contact sheet per recorded field.
int plot_command(const std::filesystem::path& run_dir, const std::filesystem::path& out);

struct crazyflie_sim_options {
    int port = 19850;
    unsigned count = 1;
    std::filesystem::path out = ".";
    double loss = 0;
    double latency_ms = 0;
    std::vector<std::size_t> without_deck;
    std::vector<std::size_t> unsettled;
    std::vector<std::size_t> needs_arming;
    unsigned protocol = 12;  ///< the firmware's CRTP protocol version
    /// Where the drones start, "X,Y" each (as an experiment's CFDrone2D agents expect them); none: a row along +x,
    /// half a metre apart.
    std::vector<std::string> positions;
};
/// `maf crazyflie-sim --port P [--count N] [--out DIR] [faults]`: virtual Crazyflies until SIGINT.
int crazyflie_sim_command(const crazyflie_sim_options& options);

/// Handles SIGINT and SIGTERM from now on by recording the signal (see `received_signal`).
void install_signal_handlers();
/// The signal that arrived (0: none yet), set by the handlers: the one piece of process-wide state that
/// POSIX signal delivery requires.
[[nodiscard]] const std::atomic<int>& received_signal();
/// Returns once SIGINT or SIGTERM arrived: for the commands that serve until stopped.
void wait_for_stop_signal();

}  // namespace maf::cli
