#include <algorithm>
// The maf command line: run, validate, plugins; `worker` is the hidden entry of Process workers.

#include <csignal>
#include <iostream>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "maf/registry.hpp"
#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"

namespace {

// Written by the signal handler, read by the run loops: the one piece of process-wide state that
// POSIX signal delivery requires.
std::atomic<int> received_signal{0};

extern "C" void on_signal(int sig) {
    received_signal.store(sig);
}

void install_signal_handlers() {
    struct sigaction action {};
    action.sa_handler = on_signal;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
}

const std::vector<std::string> log_levels{"trace", "debug", "info", "warn", "error", "critical", "off"};

/// Where `maf run --viewer` adds a WebViewer, unless the experiment has one.
struct viewer_request {
    bool wanted = false;
    std::string host = "127.0.0.1";
    int port = 8080;
};

maf::experiment load(const std::string& file, const maf::run_overrides& overrides, maf::registry& reg,
                     const viewer_request& viewer = {}) {
    maf::json config = maf::read_json_file(file);
    if (viewer.wanted && config.is_object()) {
        auto& handlers = config["log_handlers"];
        if (handlers.is_null()) {
            handlers = maf::json::array();
        }
        const bool has_one = handlers.is_array() && std::any_of(handlers.begin(), handlers.end(), [](const auto& h) {
                                 return h.is_object() && h.value("class_name", "") == "WebViewer";
                             });
        if (!has_one && handlers.is_array()) {
            handlers.push_back({{"class_name", "WebViewer"},
                                {"params", {{"config", {{"host", viewer.host}, {"port", viewer.port}}}}}});
        }
    }
    return maf::load_experiment(config, file, overrides, reg);
}

int print_plugins(const maf::registry& reg) {
    maf::kind current{};
    bool first = true;
    for (const auto* r : reg.all()) {
        if (first || r->what != current) {
            fmt::print("{}{}s:\n", first ? "" : "\n", maf::to_string(r->what));
            current = r->what;
            first = false;
        }
        fmt::print("  {:<24} {}{}\n", r->name, r->description,
                   r->origin == "built-in" ? "" : fmt::format(" [{}]", r->origin));
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{
        "maf: a multi-agent framework for collective-intelligence and drone-swarm research.\n"
        "Runs the experiment a JSON file describes, in threads or processes, in real or virtual time.",
        "maf"};
    app.set_version_flag("--version", std::string("maf ") + MAF_VERSION);
    app.require_subcommand(1);

    maf::run_options options;
    options.executable = std::filesystem::read_symlink("/proc/self/exe");
    options.signal = &received_signal;

    std::string config_file;
    maf::run_overrides overrides;
    std::string clock;
    double duration = 0;
    std::uint64_t seed = 0;
    std::string out;
    unsigned threads = 0;

    auto* run = app.add_subcommand("run", "run an experiment; records go to runs/<experiment>/<timestamp>/");
    run->add_option("config", config_file, "experiment file (JSON)")->required()->check(CLI::ExistingFile);
    auto* clock_opt =
        run->add_option("--clock", clock, "realtime (default) or virtual (as fast as possible, deterministic)")
            ->check(CLI::IsMember({"realtime", "virtual"}));
    auto* duration_opt =
        run->add_option("--duration", duration, "stop after this many seconds (simulated under --clock virtual)")
            ->check(CLI::PositiveNumber);
    auto* seed_opt = run->add_option("--seed", seed, "seed of every random choice in the run");
    auto* out_opt = run->add_option("--out", out, "write the run exactly in this directory");
    auto* threads_opt = run->add_option("--threads", threads, "threads for Thread workers (default: one per core)");
    viewer_request viewer;
    run->add_flag("--viewer", viewer.wanted, "also show the run live in a browser (adds a WebViewer, port 8080)");
    auto* viewer_port = run->add_option("--viewer-port", viewer.port, "the viewer's port (implies --viewer)")
                            ->check(CLI::Range(0, 65535));
    auto* viewer_host =
        run->add_option("--viewer-host", viewer.host, "the viewer's address; other than loopback, anyone can connect");
    run->add_option("--log-level", options.log_level, "console log level")
        ->check(CLI::IsMember(log_levels))
        ->capture_default_str();

    auto* validate = app.add_subcommand("validate", "check an experiment file without running it (exit 2 on error)");
    validate->add_option("config", config_file, "experiment file (JSON)")->required()->check(CLI::ExistingFile);

    std::vector<std::string> plugin_files;
    auto* plugins = app.add_subcommand("plugins", "list the classes an experiment can name");
    plugins->add_option("--plugin", plugin_files, "also load this plugin library (repeatable)");
    plugins->add_option("--config", config_file, "also load the plugins this experiment lists")
        ->check(CLI::ExistingFile);

    std::string scenario;
    bool reference = false;
    auto* field = app.add_subcommand("field", "what an agent perceives in a scenario: field, 3x3 pooling and action");
    field->add_option("scenario", scenario, "a scenario, or {\"cases\": [...]}, in the golden file's schema")
        ->required()
        ->check(CLI::ExistingFile);
    field->add_flag("--reference", reference, "use the plain reference implementation instead of the fast path");
    std::string png;
    field->add_option("--png", png, "also write a heatmap with the 3x3 grid and the chosen action");

    std::string metrics_dir;
    double threshold = 0.3;
    auto* metrics = app.add_subcommand("metrics", "figures of a recorded run: distances, encounters, limits, paths");
    metrics->add_option("run_dir", metrics_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    metrics->add_option("--threshold", threshold, "distance below which two agents count as a close encounter (m)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);

    int repetitions = 15;
    auto* bench = app.add_subcommand("bench", "measure speed");
    bench->require_subcommand(1);
    auto* bench_perception = bench->add_subcommand("perception", "median times of one perception step, as JSON");
    bench_perception->add_option("--repetitions", repetitions, "batches to take the median of")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));

    unsigned bench_agents = 1000;
    unsigned bench_ticks = 50;
    bool decision_only = false;
    unsigned bench_threads = 0;
    auto* bench_swarm =
        bench->add_subcommand("swarm", "time a swarm of hill climbers under the virtual clock, as JSON");
    bench_swarm->add_option("--agents", bench_agents, "number of agents")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    bench_swarm->add_option("--ticks", bench_ticks, "ticks of 100 ms to run")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    bench_swarm->add_flag("--decision-only", decision_only, "decide from pooled values without building fields");
    bench_swarm->add_option("--threads", bench_threads, "threads (default: one per core)");

    std::string run_dir;
    std::string component;
    std::string run_id;
    auto* view = app.add_subcommand("view", "replay a recorded run in the viewer's page, in a browser");
    std::filesystem::path view_dir;
    std::string view_host = "127.0.0.1";
    int view_port = 8080;
    view->add_option("run_dir", view_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    view->add_option("--port", view_port, "port to serve on (0: any free one)")
        ->capture_default_str()
        ->check(CLI::Range(0, 65535));
    view->add_option("--host", view_host, "address to serve on; other than loopback, anyone can connect")
        ->capture_default_str();

    auto* plot = app.add_subcommand("plot", "draw a recorded run: trajectories.png/.svg and field contact sheets");
    std::filesystem::path plot_dir;
    std::filesystem::path plot_out;
    plot->add_option("run_dir", plot_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    plot->add_option("--out", plot_out, "where the figures go (default: the run directory)");

    auto* cf_sim = app.add_subcommand("crazyflie-sim", "virtual Crazyflies on UDP ports (udp://127.0.0.1:PORT...)");
    maf::cli::crazyflie_sim_options cf;
    cf_sim->add_option("--port", cf.port, "the first drone's port; the others follow")
        ->capture_default_str()
        ->check(CLI::Range(1, 65535));
    cf_sim->add_option("--count", cf.count, "number of drones")->capture_default_str()->check(CLI::Range(1U, 100U));
    cf_sim->add_option("--out", cf.out, "where crazyflie_sim.csv goes")->capture_default_str();
    cf_sim->add_option("--loss", cf.loss, "probability that a datagram is lost, either way")
        ->check(CLI::Range(0.0, 0.99));
    cf_sim->add_option("--latency-ms", cf.latency_ms, "delay of every reply")->check(CLI::NonNegativeNumber);
    cf_sim->add_option("--without-deck", cf.without_deck, "drones (0, 1, ...) without a Lighthouse deck");

    auto* worker = app.add_subcommand("worker", "");  // hidden: started by `maf run` for Process workers
    worker->group("");
    worker->add_option("--run-dir", run_dir)->required();
    worker->add_option("--component", component)->required();
    worker->add_option("--run-id", run_id)->required();
    worker->add_option("--log-level", options.log_level)->check(CLI::IsMember(log_levels));

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int code = app.exit(e);
        return code == 0 ? 0 : maf::exit_config_error;
    }
    if (*clock_opt) {
        overrides.clock = clock;
    }
    if (*duration_opt) {
        overrides.duration_s = duration;
    }
    if (*seed_opt) {
        overrides.seed = seed;
    }
    if (*out_opt) {
        overrides.out = out;
    }
    if (*threads_opt) {
        overrides.threads = threads;
    }

    try {
        maf::registry reg;
        maf::register_builtins(reg);
        if (*run) {
            viewer.wanted = viewer.wanted || *viewer_port || *viewer_host;
            const auto ex = load(config_file, overrides, reg, viewer);
            install_signal_handlers();
            return maf::run_root(ex, reg, options);
        }
        if (*validate) {
            const auto ex = load(config_file, overrides, reg);
            fmt::print("{}: valid ({} components, {} communicators)\n", config_file, ex.components.size(),
                       ex.communicators.size());
            return 0;
        }
        if (*plugins) {
            for (const auto& p : plugin_files) {
                reg.load_plugin(p);
            }
            if (!config_file.empty()) {
                static_cast<void>(load(config_file, overrides, reg));
            }
            return print_plugins(reg);
        }
        if (*field) {
            return maf::cli::field_command(scenario, reference, png);
        }
        if (*metrics) {
            return maf::cli::metrics_command(metrics_dir, threshold);
        }
        if (*view) {
            install_signal_handlers();
            return maf::cli::view_command(view_dir, view_host, view_port, received_signal);
        }
        if (*cf_sim) {
            install_signal_handlers();
            return maf::cli::crazyflie_sim_command(cf, received_signal);
        }
        if (*plot) {
            return maf::cli::plot_command(plot_dir, plot_out);
        }
        if (*bench_perception) {
            return maf::cli::bench_perception(repetitions);
        }
        if (*bench_swarm) {
            return maf::cli::bench_swarm(bench_agents, bench_ticks, decision_only, bench_threads);
        }
        install_signal_handlers();
        return maf::run_child(run_dir, component, run_id, options);
    } catch (const maf::config_error& e) {
        fmt::print(stderr, "maf: config error: {}\n", e.what());
        return maf::exit_config_error;
    } catch (const std::exception& e) {
        fmt::print(stderr, "maf: error: {}\n", e.what());
        return maf::exit_failure;
    }
}
