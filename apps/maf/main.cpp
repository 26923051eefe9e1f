// The maf command line: one function per subcommand declares its options and calls the command
// (commands.hpp), with the built-in classes from the composition root; the exit statuses of the README
// (0 done, 1 failed, 2 config or usage error). CLI11 is used in this file only.

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/lsan_interface.h>
#endif

#include "builtins.hpp"
#include "commands.hpp"
#include "runtime/runtime.hpp"

namespace maf::cli {
namespace {

const std::vector<std::string> log_level_names(maf::log_levels.begin(), maf::log_levels.end());

/// The options of `run`; `validate`, `plugins` and `worker` use some of them.
struct run_command_options {
    std::string config_file;
    std::string clock;
    double duration = 0;
    double speed = 0;
    std::uint64_t seed = 0;
    std::string out;
    unsigned threads = 0;
    viewer_request viewer;
    run_options run;
    run_overrides overrides;
};

/// `maf run CONFIG.json [overrides] [--viewer...]`: the experiment, from start to summary.
void add_run(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    auto* run = app.add_subcommand("run", "run an experiment; records go to runs/<experiment>/<timestamp>/");
    run->add_option("config", o->config_file, "experiment file (JSON)")->required()->check(CLI::ExistingFile);
    auto* clock =
        run->add_option("--clock", o->clock, "realtime (default) or virtual (as fast as possible, deterministic)")
            ->check(CLI::IsMember({"realtime", "virtual"}));
    auto* duration =
        run->add_option("--duration", o->duration, "stop after this many seconds (simulated under --clock virtual)")
            ->check(CLI::PositiveNumber);
    auto* speed = run->add_option("--speed", o->speed,
                                  "under --clock virtual, simulated seconds per second (1: real time), to watch a run")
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
        ->check(CLI::IsMember(log_level_names))
        ->capture_default_str();
    run->footer(
        "Ctrl-C or SIGTERM stops the run (Crazyflies land). Ctrl-\\ (SIGQUIT) is the emergency stop: every "
        "Crazyflie's motors off at once, and the run fails (exit status 1).");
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
        if (*speed) {
            o->overrides.speed = o->speed;
        }
        if (*out) {
            o->overrides.out = o->out;
        }
        if (*threads) {
            o->overrides.threads = o->threads;
        }
        o->viewer.wanted = o->viewer.wanted || *viewer_port || *viewer_host;
        const auto ex = load(o->config_file, o->overrides, reg, o->viewer);
        const bool watched = std::any_of(ex.components.begin(), ex.components.end(),
                                         [](const component_spec& c) { return c.class_name == "WebViewer"; });
        if (watched && ex.run.clock == clock_kind::virtual_time && !ex.run.speed) {
            fmt::print(stderr,
                       "maf run: the virtual clock runs as fast as it can, and the viewer's page will show "
                       "the end; add --speed 1 to watch it in real time\n");
        }
        install_signal_handlers();
        status = run_root(ex, reg, o->run);
    });
}

/// Beyond this, what worker processes publish makes a run slow (measured: 200 drones with their fields, 56 MB/s).
constexpr std::uint64_t costly_traffic_bytes_per_s = std::uint64_t{5} << 20U;

/// `maf validate CONFIG.json`: every check of `run`, and nothing started.
void add_validate(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    auto* validate = app.add_subcommand("validate", "check an experiment file without running it (exit 2 on error)");
    validate->add_option("config", o->config_file, "experiment file (JSON)")->required()->check(CLI::ExistingFile);
    validate->callback([o, &reg, &status] {
        const auto ex = load(o->config_file, {}, reg);
        fmt::print("{}: valid ({} components, {} communicators; a run needs about {} of memory)\n", o->config_file,
                   ex.components.size(), ex.communicators.size(), format_bytes(ex.memory.bytes));
        if (const auto& t = ex.process_traffic; t.bytes_per_s > 0) {
            const auto per_s = static_cast<std::uint64_t>(t.bytes_per_s);
            fmt::print("the worker processes publish about {}/s through their communicator, before encoding\n",
                       format_bytes(per_s));
            if (per_s > costly_traffic_bytes_per_s) {
                fmt::print(stderr,
                           "maf validate: warning: that much crosses processes on every tick ({} publish it): 200 "
                           "drones publishing their 84 x 84 fields over Redis in 4 processes tick about 0.5 times a "
                           "second, and 30 times or more without them. Give drones publish_field false unless "
                           "another process reads their fields (a FieldStateLogger, the viewer)\n",
                           t.publishers);
            }
        }
        status = 0;
    });
}

/// `maf plugins [--plugin LIB] [--config CONFIG.json]`: the classes an experiment can name.
void add_plugins(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    auto files = std::make_shared<std::vector<std::string>>();
    auto* plugins = app.add_subcommand("plugins", "list the classes an experiment can name");
    plugins->add_option("--plugin", *files, "also load this plugin library (repeatable)");
    plugins->add_option("--config", o->config_file, "also load the plugins this experiment lists")
        ->check(CLI::ExistingFile);
    auto details = std::make_shared<std::string>();
    auto* details_option =
        plugins
            ->add_option("--details", *details,
                         "the config keys of this class (type, default, meaning), or without a name of every class")
            ->expected(0, 1);
    plugins->callback([o, files, details, details_option, &reg, &status] {
        for (const auto& p : *files) {
            reg.load_plugin(p);
        }
        if (!o->config_file.empty()) {
            static_cast<void>(load(o->config_file, {}, reg));
        }
        status = details_option->count() != 0U
                     ? print_class_details(reg, details->empty() ? std::nullopt : std::optional(*details))
                     : print_plugins(reg);
    });
}

/// The hidden `maf worker`, started by the root for each Process worker.
void add_worker(CLI::App& app, registry& reg, int& status, const std::shared_ptr<run_command_options>& o) {
    struct worker_options {
        std::string run_dir;
        std::string process;
        std::string run_id;
    };
    auto w = std::make_shared<worker_options>();
    auto* worker = app.add_subcommand("worker", "");  // hidden: started by `maf run` for Process workers
    worker->group("");
    worker->add_option("--run-dir", w->run_dir)->required();
    worker->add_option("--process", w->process)->required();
    worker->add_option("--run-id", w->run_id)->required();
    worker->add_option("--log-level", o->run.log_level)->check(CLI::IsMember(log_level_names));
    worker->callback([o, w, &reg, &status] {
        install_signal_handlers();
        status = run_child(w->run_dir, w->process, w->run_id, reg, o->run);
    });
}

/// run, validate, plugins and worker, which share their options.
void add_run_commands(CLI::App& app, registry& reg, int& status) {
    auto o = std::make_shared<run_command_options>();
    o->run.executable = std::filesystem::read_symlink("/proc/self/exe");
    o->run.signal = &received_signal();
    add_run(app, reg, status, o);
    add_validate(app, reg, status, o);
    add_plugins(app, reg, status, o);
    add_worker(app, reg, status, o);
}

/// `maf host --redis HOST:PORT [--name NAME]`.
void add_host(CLI::App& app, registry& reg, int& status) {
    auto o = std::make_shared<host_options>();
    auto redis = std::make_shared<std::string>();
    auto password_env = std::make_shared<std::string>();
    auto user = std::make_shared<std::string>();
    auto db = std::make_shared<int>(0);
    auto ns = std::make_shared<std::string>("maf");
    o->executable = std::filesystem::read_symlink("/proc/self/exe");
    o->signal = &received_signal();
    std::array<char, 256> name{};
    gethostname(name.data(), name.size() - 1);
    o->name = name.data();
    auto* host = app.add_subcommand(
        "host", "join runs through a Redis server and host the processes (shards) they place on this machine");
    host->add_option("--redis", *redis, "HOST:PORT of the run's redis-server, as this machine reaches it")->required();
    host->add_option("--name", o->name, "how experiments name this host (in \"hosts\")")->capture_default_str();
    host->add_option("--password-env", *password_env, "environment variable holding the server's password");
    host->add_option("--user", *user,
                     "the Redis ACL user of that password (docs/security.md); default: the default user");
    host->add_option("--db", *db, "Redis database")->capture_default_str();
    host->add_option("--namespace", *ns, "the key namespace of the runs (the communicator's namespace)")
        ->capture_default_str();
    host->add_option("--dir", o->dir, "where the runs' directories and logs go on this machine")->capture_default_str();
    host->add_option("--job-key-env", o->job_key_env,
                     "environment variable holding the key the roots sign jobs with (docs/security.md)")
        ->capture_default_str();
    host->add_option("--job-key-file", o->job_key_file,
                     "a file (mode 600) holding that key instead; `openssl rand -hex 32 > FILE` makes one");
    host->add_option("--log-level", o->log_level, "on the terminal")
        ->capture_default_str()
        ->check(CLI::IsMember(log_level_names));
    host->footer("Ctrl-C ends the processes it runs (their runs fail, naming this host) and leaves.");
    host->callback([o, redis, password_env, user, db, ns, &reg, &status] {
        const auto colon = redis->rfind(':');
        if (colon == std::string::npos || colon + 1 == redis->size()) {
            throw CLI::ValidationError("--redis", "expected HOST:PORT, found " + *redis);
        }
        json config{{"host", redis->substr(0, colon)},
                    {"port", std::stoi(redis->substr(colon + 1))},
                    {"db", *db},
                    {"namespace", *ns}};
        if (!password_env->empty()) {
            config["password_env"] = *password_env;
        }
        if (!user->empty()) {
            config["user"] = *user;
        }
        o->meet = {"RedisCommunicator", config, "--redis"};
        install_signal_handlers();
        status = run_host(*o, reg);
    });
}

void add_field_command(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path scenario;
        bool reference = false;
        std::filesystem::path png;
    };
    auto o = std::make_shared<options>();
    auto* field = app.add_subcommand(
        "field", "what an agent perceives in a scenario: field, 3x3 (or 3x3x3) pooling and action, as JSON");
    field->add_option("scenario", o->scenario, "a scenario, or {\"cases\": [...]}, in the golden file's schema")
        ->required()
        ->check(CLI::ExistingFile);
    field->add_flag("--reference", o->reference, "use the plain reference implementation instead of the fast path");
    field->add_option("--png", o->png, "also write a heatmap with the 3x3 grid and the chosen action (2D only)");
    field->footer(
        "A scenario whose center is [x, y, z] is 3D (docs/perception-3d.md): its points are [x, y, z], its\n"
        "vicinity_limit {x, y, z}, its space_limit has z_min and z_max, and the field is [z][y][x].");
    field->callback([o, &status] { status = field_command(o->scenario, o->reference, o->png); });
}

void add_metrics_command(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path run_dir;
        double threshold = 0.3;
    };
    auto o = std::make_shared<options>();
    auto* metrics = app.add_subcommand("metrics", "figures of a recorded run: distances, encounters, limits, paths");
    metrics->add_option("run_dir", o->run_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    metrics->add_option("--threshold", o->threshold, "distance below which two agents count as a close encounter (m)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    metrics->callback([o, &status] { status = metrics_command(o->run_dir, o->threshold); });
}

/// `maf compare RUN_A RUN_B` and `maf sweep SWEEP.json`.
void add_research_commands(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path a;
        std::filesystem::path b;
        double max_offset_s = 10;  // a Crazyflie waits about 5 s on the ground for its estimate to settle
        std::filesystem::path plot;
        std::vector<std::string> pairs;
        bool json = false;
        std::filesystem::path sweep;
        std::filesystem::path out;
        unsigned jobs = 0;
    };
    auto o = std::make_shared<options>();
    auto* compare = app.add_subcommand(
        "compare", "the gap between two runs of one experiment: time offset, per-agent errors, swarm figures");
    compare->add_option("run_a", o->a, "a run directory")->required()->check(CLI::ExistingDirectory);
    compare->add_option("run_b", o->b, "a run directory, or a crazyflie_sim.csv of virtual Crazyflies' true states")
        ->required()
        ->check(CLI::ExistingPath);
    compare->add_option("--max-offset", o->max_offset_s, "largest time offset to look for (s)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    compare->add_option("--plot", o->plot, "write an overlay of both runs' trajectories to this PNG");
    compare->add_option("--pair", o->pairs, "match agent ID_A of A with ID_B of B (ids differ between drone kinds)")
        ->type_name("ID_A=ID_B");
    compare->add_flag("--json", o->json, "print JSON instead of tables");
    compare->callback(
        [o, &status] { status = compare_command(o->a, o->b, o->max_offset_s, o->pairs, o->plot, o->json); });

    auto* sweep = app.add_subcommand(
        "sweep", "runs an experiment over a grid of parameters and seeds in parallel; sweep.csv and sweep.png");
    sweep->add_option("sweep_file", o->sweep, "a sweep file (docs/sweeps.md)")->required()->check(CLI::ExistingFile);
    sweep->add_option("--out", o->out, "the sweep's directory (default runs/sweeps/<name>); run again to resume");
    sweep->add_option("--jobs", o->jobs, "runs at a time (default: one per core)");
    sweep->footer("An interrupted sweep resumes where it stopped when run again with the same --out.");
    sweep->callback([o, &status] {
        status = sweep_command(o->sweep, o->out.empty() ? std::nullopt : std::optional(o->out), o->jobs);
    });
}

/// `maf bench perception`, `swarm`, `distributed`, `crazyflies`, `dqn` and `python`.
void add_bench_commands(CLI::App& app, registry& reg, learning_library& learning, int& status) {
    struct options {
        int repetitions = 15;
        unsigned threads = 0;
        bool three_d = false;
    };
    auto o = std::make_shared<options>();
    auto* bench = app.add_subcommand("bench", "measure speed");
    bench->require_subcommand(1);
    auto* perception = bench->add_subcommand("perception", "median times of one perception step, as JSON");
    perception->add_option("--repetitions", o->repetitions, "batches to take the median of")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    perception->add_flag("--3d", o->three_d, "the 3D perception (84^3 voxels, 27 pooled values)");
    perception->callback([o, &status] { status = bench_perception(o->repetitions, o->three_d); });

    auto sb = std::make_shared<swarm_bench>();
    auto* swarm = bench->add_subcommand(
        "swarm",
        "time a swarm of hill climbers at 10 Hz: ticks/s under the virtual clock, or the share of periods "
        "skipped and steps/s in real time; as JSON");
    swarm->add_option("--agents", sb->agents, "number of agents")
        ->capture_default_str()
        ->check(CLI::Range(1U, max_components));
    swarm->add_option("--clock", sb->clock, "virtual (as fast as possible) or realtime (paced by the wall clock)")
        ->capture_default_str()
        ->check(CLI::IsMember({"virtual", "realtime"}));
    swarm->add_option("--ticks", sb->ticks, "ticks of 100 ms to run under the virtual clock")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    swarm->add_option("--seconds", sb->seconds, "seconds to run in real time")
        ->capture_default_str()
        ->check(CLI::Range(0.5, 3600.0));
    swarm->add_flag("--decision-only", sb->decision_only, "decide from pooled values without building fields");
    swarm->add_flag("--3d", sb->spatial, "VirtualDrone3D in a 3D world (84^3 fields, 27 actions)");
    swarm->add_option("--threads", sb->threads, "threads (default: one per core)");
    swarm->add_flag("!--no-blocks", sb->blocks,
                    "step each drone as a component of its own (the reference path) rather than in blocks");
    swarm->add_flag("--compare", sb->compare,
                    "run the reference path and the blocks one after the other, --repeat times each, and report "
                    "the medians and their ratio");
    swarm->add_option("--repeat", sb->repeat, "runs of each path; the median is reported")
        ->capture_default_str()
        ->check(CLI::Range(1U, 100U));
    swarm->callback([sb, &reg, &status] { status = bench_swarm(reg, *sb); });

    auto db = std::make_shared<distributed_bench>();
    auto* distributed = bench->add_subcommand(
        "distributed",
        "time a real-time swarm of hill climbers at 10 Hz on Redis, spread over worker processes: the share of "
        "periods skipped, CPU per drone-step and the Redis server's CPU share, as JSON");
    distributed->add_option("--agents", db->agents, "number of drones")
        ->capture_default_str()
        ->check(CLI::Range(1U, max_components));
    distributed->add_option("--processes", db->processes, "worker processes the drones are spread over (shards)")
        ->capture_default_str()
        ->check(CLI::Range(1U, 1024U));
    distributed->add_flag("--reference-layout", db->reference_layout,
                          "one process per drone, as the reference runs them (--processes is ignored)");
    distributed->add_option("--seconds", db->seconds, "seconds to run")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 3600.0));
    distributed->add_flag("--decision-only", db->decision_only, "decide from pooled values without building fields");
    distributed->add_option("--redis", db->redis,
                            "HOST:PORT of a running redis-server (default: start one on 127.0.0.1)");
    distributed->add_option("--encoding", db->encoding, "how states cross Redis")
        ->capture_default_str()
        ->check(CLI::IsMember({"json", "msgpack"}));
    distributed->add_option("--threads", db->threads, "threads per process (default: one per core)");
    distributed->callback([db, &reg, &status] { status = bench_distributed(reg, *db); });

    auto cb = std::make_shared<crazyflie_bench>();
    auto* crazyflies = bench->add_subcommand(
        "crazyflies",
        "fly CFDrone2D hill climbers against virtual Crazyflies on virtual Crazyradios in real time, three runs "
        "(tables "
        "of contents not cached, cached, one radio unplugged half way): when all are airborne, setpoint rate and age, "
        "position log rate, landing; as JSON");
    crazyflies->add_option("--drones", cb->drones, "number of drones")
        ->capture_default_str()
        ->check(CLI::Range(1U, 100U));
    crazyflies->add_option("--radios", cb->radios, "number of virtual Crazyradios, the drones split over them")
        ->capture_default_str()
        ->check(CLI::Range(1U, 8U));
    crazyflies->add_option("--loss", cb->loss, "probability that a radio packet or its ack is lost")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 0.5));
    crazyflies->add_option("--seconds", cb->seconds, "length of each run, from its start")
        ->capture_default_str()
        ->check(CLI::Range(5.0, 600.0));
    crazyflies->callback([cb, &reg, &status] { status = bench_crazyflies(reg, *cb); });

    auto* dqn = bench->add_subcommand(
        "dqn", "DQN updates/s, batched inference per agent-step, and ticks/s of DQN swarms, as JSON");
    dqn->add_option("--threads", o->threads, "threads (default: one per core)");
    dqn->callback([o, &reg, &learning, &status] { status = bench_dqn(reg, learning, o->threads); });

    auto* python = bench->add_subcommand(
        "python", "microseconds per decision of a PythonController against HillClimbingController, as JSON");
    python->add_option("--repetitions", o->repetitions, "batches to take the median of")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000));
    python->callback([o, &reg, &status] { status = bench_python(reg, o->repetitions); });
}

/// `maf train TRAINING.json` and `maf eval MODEL EXPERIMENT`.
void add_learning_commands(CLI::App& app, registry& reg, learning_library& learning, int& status) {
    struct options {
        std::filesystem::path file;
        std::filesystem::path out;
        unsigned threads = 1;
        std::filesystem::path model;
        std::filesystem::path experiment;
        learning::eval_options eval;
        std::string reward;
        bool json = false;
    };
    auto o = std::make_shared<options>();
    auto* train = app.add_subcommand(
        "train", "train a Q-network for DQNController (Double DQN or imitation) or an actor for ActorController (TD3)");
    train->footer("A training file:\n" + std::string(learning::example_training_file) +
                  "\nRelative paths start at the training file's folder. Writes model.pt, best.pt, train.csv, "
                  "learning_curve.png and summary.json into --out (docs/learning.md).");
    train->add_option("training", o->file, "training file (JSON)")->required()->check(CLI::ExistingFile);
    train->add_option("--out", o->out, "where the models and train.csv go (default: <training>-out beside the file)");
    train->add_option("--threads", o->threads, "simulation and libtorch threads; results repeat for a given count")
        ->capture_default_str()
        ->check(CLI::Range(1U, 256U));
    train->callback(
        [o, &reg, &learning, &status] { status = train_command(reg, learning, o->file, o->out, o->threads); });

    auto* eval = app.add_subcommand(
        "eval", "fly a model on an experiment beside the experiment's own controllers, and compare their figures");
    eval->add_option("model", o->model, "a TorchScript Q-network or actor (maf train's model.pt)")
        ->required()
        ->check(CLI::ExistingFile);
    eval->add_option("experiment", o->experiment, "experiment file (JSON)")->required()->check(CLI::ExistingFile);
    eval->add_option("--input", o->eval.input, "the model's input")
        ->capture_default_str()
        ->check(CLI::IsMember({"pooled", "field"}));
    eval->add_option("--frames", o->eval.frames, "stacked fields of a field model")
        ->capture_default_str()
        ->check(CLI::Range(1, 64));
    eval->add_option("--duration", o->eval.duration_s, "simulated seconds of each run")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    eval->add_option("--epsilon", o->eval.epsilon,
                     "the model's exploration: a Q-network's epsilon (1: a random policy), an actor's noise")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 1.0));
    eval->add_option("--max-speed", o->eval.max_speed, "an actor's max_speed (m/s of an output 1)")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    eval->add_option("--out", o->eval.out, "where both runs' records go (default: runs/eval/<experiment>/<timestamp>)");
    eval->add_option("--reward", o->reward, "the reward's weights as JSON, e.g. '{\"outside\": 5}'");
    eval->add_option("--threads", o->eval.threads, "threads")->capture_default_str()->check(CLI::Range(1U, 256U));
    eval->add_flag("--json", o->json, "print both sides' figures as JSON");
    eval->callback([o, &reg, &learning, &status] {
        if (o->eval.out.empty()) {  // timestamped, as maf run's: a second eval does not meet the first
            run_settings where;
            where.name = o->experiment.stem().string();
            where.runs_root = std::filesystem::path("runs") / "eval";
            o->eval.out = make_run_dir(where);
        }
        if (!o->reward.empty()) {
            try {
                o->eval.reward = nlohmann::json::parse(o->reward);
            } catch (const nlohmann::json::parse_error& e) {
                throw config_error("--reward", fmt::format("not JSON: {}", e.what()));
            }
        }
        status = eval_command(reg, learning, o->model, o->experiment, o->eval, o->json);
    });
}

void add_view_command(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path run_dir;
        std::string host = "127.0.0.1";
        int port = 8080;
    };
    auto o = std::make_shared<options>();
    auto* view = app.add_subcommand("view", "replay a recorded run in the viewer's page, in a browser");
    view->add_option("run_dir", o->run_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    view->add_option("--port", o->port, "port to serve on (0: any free one)")
        ->capture_default_str()
        ->check(CLI::Range(0, 65535));
    view->add_option("--host", o->host, "address to serve on; other than loopback, anyone can connect")
        ->capture_default_str();
    view->callback([o, &status] {
        install_signal_handlers();
        status = view_command(o->run_dir, o->host, o->port);
    });
}

void add_plot_command(CLI::App& app, int& status) {
    struct options {
        std::filesystem::path run_dir;
        std::filesystem::path out;
    };
    auto o = std::make_shared<options>();
    auto* plot = app.add_subcommand("plot", "draw a recorded run: trajectories.png/.svg and field contact sheets");
    plot->add_option("run_dir", o->run_dir, "a run directory with positions.csv")
        ->required()
        ->check(CLI::ExistingDirectory);
    plot->add_option("--out", o->out, "where the figures go (default: the run directory)");
    plot->callback([o, &status] { status = plot_command(o->run_dir, o->out); });
}

void add_crazyflie_sim_command(CLI::App& app, int& status) {
    auto o = std::make_shared<crazyflie_sim_options>();
    auto* sim = app.add_subcommand("crazyflie-sim", "virtual Crazyflies on UDP ports (udp://127.0.0.1:PORT...)");
    sim->add_option("--port", o->port, "the first drone's port; the others follow")
        ->capture_default_str()
        ->check(CLI::Range(1, 65535));
    auto* count =
        sim->add_option("--count", o->count, "number of drones")->capture_default_str()->check(CLI::Range(1U, 100U));
    auto* positions = sim->add_option("--positions", o->positions,
                                      "where the drones start, X,Y in metres each, as the experiment's drones "
                                      "expect them (default: a row along +x, 0.5 m apart)");
    sim->add_option("--out", o->out, "where crazyflie_sim.csv goes")->capture_default_str();
    sim->add_option("--loss", o->loss, "probability that a datagram is lost, either way")->check(CLI::Range(0.0, 0.99));
    sim->add_option("--latency-ms", o->latency_ms, "delay of every reply")->check(CLI::NonNegativeNumber);
    sim->add_option("--without-deck", o->without_deck, "drones (0, 1, ...) without a Lighthouse deck");
    sim->add_option("--unsettled", o->unsettled, "drones whose position estimate never settles (no position fix)");
    sim->add_option("--needs-arming", o->needs_arming, "drones whose motors wait to be armed (Bolts, 2.1 Brushless)");
    sim->add_option("--protocol", o->protocol,
                    "the firmware's CRTP protocol version: 12 today, 8 or less before 2025.02 (hover as type 5)")
        ->capture_default_str()
        ->check(CLI::Range(1U, 255U));
    sim->callback([o, count, positions, &status] {
        if (*positions && !*count) {
            if (o->positions.size() > 100) {
                throw CLI::ValidationError("--positions", "at most 100 drones, as --count");
            }
            o->count = static_cast<unsigned>(o->positions.size());
        }
        if (o->port + static_cast<int>(o->count) - 1 > 65535) {  // the last drone's port would not exist
            throw CLI::ValidationError("--port",
                                       fmt::format("{} drones from port {} end past port 65535", o->count, o->port));
        }
        install_signal_handlers();
        status = crazyflie_sim_command(*o);
    });
}

/// Ends the process with `status` once what it printed is written, skipping the exit handlers: libtorch's
/// OpenMP workers spun in them for 5 to 50 s after `maf eval`, and held back its piped output. Every file a
/// command writes is closed when the command returns.
[[noreturn]] void exit_now(int status) {
    spdlog::shutdown();
    std::fflush(nullptr);
#if defined(__SANITIZE_ADDRESS__)
    __lsan_do_leak_check();  // what the skipped exit handlers would have done
#endif
    std::_Exit(status);
}

}  // namespace
}  // namespace maf::cli

int main(int argc, char** argv) {
    CLI::App app{
        "maf: a multi-agent framework for collective-intelligence and drone-swarm research.\n"
        "Runs the experiment a JSON file describes, in threads or processes, in real or virtual time.",
        "maf"};
    app.set_version_flag("--version", std::string("maf ") + MAF_VERSION);
    app.require_subcommand(1);

    int status = 0;
    try {
        maf::registry reg;
        const maf::optional_libraries libraries;
        maf::register_builtins(reg, libraries);
        maf::cli::add_run_commands(app, reg, status);
        maf::cli::add_host(app, reg, status);
        maf::cli::add_field_command(app, status);
        maf::cli::add_metrics_command(app, status);
        maf::cli::add_research_commands(app, status);
        maf::cli::add_bench_commands(app, reg, *libraries.learning, status);
        maf::cli::add_learning_commands(app, reg, *libraries.learning, status);
        maf::cli::add_view_command(app, status);
        maf::cli::add_plot_command(app, status);
        maf::cli::add_crazyflie_sim_command(app, status);
        try {
            app.parse(argc, argv);
        } catch (const CLI::ParseError& e) {
            const int code = app.exit(e);
            maf::cli::exit_now(code == 0 ? 0 : maf::exit_config_error);
        }
        maf::cli::exit_now(status);
    } catch (const maf::config_error& e) {
        fmt::print(stderr, "maf: config error: {}\n", e.what());
        maf::cli::exit_now(maf::exit_config_error);
    } catch (const std::exception& e) {
        fmt::print(stderr, "maf: error: {}\n", e.what());
        maf::cli::exit_now(maf::exit_failure);
    }
}
