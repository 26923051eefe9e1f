// `maf run`, `maf validate`, `maf plugins` and the hidden `maf worker`: the commands that load experiments.

#include <algorithm>

#include <fmt/format.h>

#include "commands.hpp"
#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"

namespace maf::cli {

namespace {

const std::vector<std::string> log_levels{"trace", "debug", "info", "warn", "error", "critical", "off"};

/// Where `maf run --viewer` adds a WebViewer, unless the experiment has one.
struct viewer_request {
    bool wanted = false;
    std::string host = "127.0.0.1";
    int port = 8080;
};

/// The options of `run`; `validate` and `plugins` use some of them.
struct run_command_options {
    std::string config_file;
    std::string clock;
    double duration = 0;
    std::uint64_t seed = 0;
    std::string out;
    unsigned threads = 0;
    viewer_request viewer;
    run_options run;
    run_overrides overrides;
};

/// Adds a WebViewer (at `viewer`'s address) to `config`'s log handlers, unless it has one.
void add_viewer(json& config, const viewer_request& viewer) {
    if (!config.is_object()) {
        return;  // reported by the loader
    }
    auto& handlers = config["log_handlers"];
    if (handlers.is_null()) {
        handlers = json::array();
    }
    const bool has_one = handlers.is_array() && std::any_of(handlers.begin(), handlers.end(), [](const auto& h) {
                             return h.is_object() && h.value("class_name", "") == "WebViewer";
                         });
    if (!has_one && handlers.is_array()) {
        handlers.push_back(
            {{"class_name", "WebViewer"}, {"params", {{"config", {{"host", viewer.host}, {"port", viewer.port}}}}}});
    }
}

experiment load(const std::string& file, const run_overrides& overrides, registry& reg,
                const viewer_request& viewer = {}) {
    json config = read_json_file(file);
    if (viewer.wanted) {
        add_viewer(config, viewer);
    }
    return load_experiment(config, file, overrides, reg);
}

int print_plugins(const registry& reg) {
    kind current{};
    bool first = true;
    for (const auto* r : reg.all()) {
        if (first || r->what != current) {
            fmt::print("{}{}s:\n", first ? "" : "\n", to_string(r->what));
            current = r->what;
            first = false;
        }
        fmt::print("  {:<24} {}{}\n", r->name, r->description,
                   r->origin == "built-in" ? "" : fmt::format(" [{}]", r->origin));
    }
    return 0;
}

void add_run(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    auto* run = app.add_subcommand("run", "run an experiment; records go to runs/<experiment>/<timestamp>/");
    run->add_option("config", o->config_file, "experiment file (JSON)")->required()->check(CLI::ExistingFile);
    auto* clock =
        run->add_option("--clock", o->clock, "realtime (default) or virtual (as fast as possible, deterministic)")
            ->check(CLI::IsMember({"realtime", "virtual"}));
    auto* duration =
        run->add_option("--duration", o->duration, "stop after this many seconds (simulated under --clock virtual)")
            ->check(CLI::PositiveNumber);
    auto* seed = run->add_option("--seed", o->seed, "seed of every random choice in the run");
    auto* out = run->add_option("--out", o->out, "write the run exactly in this directory");
    auto* threads = run->add_option("--threads", o->threads, "threads for Thread workers (default: one per core)");
    run->add_flag("--viewer", o->viewer.wanted, "also show the run live in a browser (adds a WebViewer, port 8080)");
    auto* viewer_port = run->add_option("--viewer-port", o->viewer.port, "the viewer's port (implies --viewer)")
                            ->check(CLI::Range(0, 65535));
    auto* viewer_host = run->add_option("--viewer-host", o->viewer.host,
                                        "the viewer's address; other than loopback, anyone can connect");
    run->add_option("--log-level", o->run.log_level, "console log level")
        ->check(CLI::IsMember(log_levels))
        ->capture_default_str();
    run->callback([=, &reg, &status] {
        if (*clock) {
            o->overrides.clock = o->clock;
        }
        if (*duration) {
            o->overrides.duration_s = o->duration;
        }
        if (*seed) {
            o->overrides.seed = o->seed;
        }
        if (*out) {
            o->overrides.out = o->out;
        }
        if (*threads) {
            o->overrides.threads = o->threads;
        }
        o->viewer.wanted = o->viewer.wanted || *viewer_port || *viewer_host;
        const auto ex = load(o->config_file, o->overrides, reg, o->viewer);
        install_signal_handlers();
        status = run_root(ex, reg, o->run);
    });
}

void add_validate(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    auto* validate = app.add_subcommand("validate", "check an experiment file without running it (exit 2 on error)");
    validate->add_option("config", o->config_file, "experiment file (JSON)")->required()->check(CLI::ExistingFile);
    validate->callback([o, &reg, &status] {
        const auto ex = load(o->config_file, {}, reg);
        fmt::print("{}: valid ({} components, {} communicators)\n", o->config_file, ex.components.size(),
                   ex.communicators.size());
        status = 0;
    });
}

void add_plugins(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    auto files = std::make_shared<std::vector<std::string>>();
    auto* plugins = app.add_subcommand("plugins", "list the classes an experiment can name");
    plugins->add_option("--plugin", *files, "also load this plugin library (repeatable)");
    plugins->add_option("--config", o->config_file, "also load the plugins this experiment lists")
        ->check(CLI::ExistingFile);
    plugins->callback([o, files, &reg, &status] {
        for (const auto& p : *files) {
            reg.load_plugin(p);
        }
        if (!o->config_file.empty()) {
            static_cast<void>(load(o->config_file, {}, reg));
        }
        status = print_plugins(reg);
    });
}

void add_worker(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    struct worker_options {
        std::string run_dir;
        std::string component;
        std::string run_id;
    };
    auto w = std::make_shared<worker_options>();
    auto* worker = app.add_subcommand("worker", "");  // hidden: started by `maf run` for Process workers
    worker->group("");
    worker->add_option("--run-dir", w->run_dir)->required();
    worker->add_option("--component", w->component)->required();
    worker->add_option("--run-id", w->run_id)->required();
    worker->add_option("--log-level", o->run.log_level)->check(CLI::IsMember(log_levels));
    worker->callback([o, w, &reg, &status] {
        install_signal_handlers();
        status = run_child(w->run_dir, w->component, w->run_id, reg, o->run);
    });
}

}  // namespace

void add_run_commands(CLI::App& app, registry& reg, int& status) {
    auto o = std::make_shared<run_command_options>();
    o->run.executable = std::filesystem::read_symlink("/proc/self/exe");
    o->run.signal = &received_signal();
    add_run(app, reg, status, o);
    add_validate(app, reg, status, o);
    add_plugins(app, reg, status, o);
    add_worker(app, reg, status, o);
}

}  // namespace maf::cli
