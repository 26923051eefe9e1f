#include "runtime/runtime.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <optional>
#include <random>
#include <thread>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "maf/status.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

namespace {

using namespace std::chrono_literals;
using clock_type = std::chrono::steady_clock;

/// What each component reports when it stops; children send it through the communicator.
struct component_stats {
    static constexpr std::string_view type_name = "maf.component_stats";
    std::string component;
    std::uint64_t steps = 0;
    std::uint64_t overruns = 0;
    std::uint64_t skipped = 0;
    double longest_step_ms = 0;
};

void to_json(json& j, const component_stats& s) {
    j = json{{"component", s.component},
             {"steps", s.steps},
             {"overruns", s.overruns},
             {"skipped", s.skipped},
             {"longest_step_ms", s.longest_step_ms}};
}

void from_json(const json& j, component_stats& s) {
    j.at("component").get_to(s.component);
    j.at("steps").get_to(s.steps);
    j.at("overruns").get_to(s.overruns);
    j.at("skipped").get_to(s.skipped);
    j.at("longest_step_ms").get_to(s.longest_step_ms);
}

}  // namespace

void to_json(json& j, const run_status& s) {
    j = json{{"experiment", s.experiment}, {"running", s.running}, {"wall_s", s.wall_s},
             {"components", s.components}, {"steps", s.steps},     {"overruns", s.overruns}};
}

void from_json(const json& j, run_status& s) {
    j.at("experiment").get_to(s.experiment);
    j.at("running").get_to(s.running);
    j.at("wall_s").get_to(s.wall_s);
    j.at("components").get_to(s.components);
    j.at("steps").get_to(s.steps);
    j.at("overruns").get_to(s.overruns);
}

namespace {

constexpr std::string_view stats_channel = "maf.stats";
constexpr auto status_period = std::chrono::milliseconds(500);

/// Publishes a process's `run_status` (under "root", or a worker's component path) every status_period.
class status_publisher {
public:
    status_publisher(std::string experiment, std::string id, std::size_t components, const run_control& control,
                     std::vector<communicator*> comms, spdlog::logger& log)
        : experiment_(std::move(experiment)),
          id_(std::move(id)),
          components_(components),
          control_(control),
          comms_(std::move(comms)),
          log_(log),
          start_(clock_type::now()),
          next_(start_) {}

    /// Publishes when the period is over.
    void poll() {
        if (clock_type::now() >= next_) {
            next_ += status_period;
            publish(true);
        }
    }
    void publish(bool running) {
        const run_status status{
            experiment_, running,          std::chrono::duration<double>(clock_type::now() - start_).count(),
            components_, control_.steps(), control_.overruns()};
        for (auto* c : comms_) {
            try {
                c->publish(status_channel, id_, status);
            } catch (const communicator_error& e) {
                log_.warn("could not publish the run's status: {}", e.what());
            }
        }
    }

private:
    std::string experiment_;
    std::string id_;
    std::size_t components_;
    const run_control& control_;
    std::vector<communicator*> comms_;
    spdlog::logger& log_;
    clock_type::time_point start_;
    clock_type::time_point next_;
};

component_stats stats_of(const task& t) {
    return {t.ctx->name(), t.steps, t.overruns, t.skipped,
            std::chrono::duration<double, std::milli>(t.longest_step).count()};
}

std::shared_ptr<spdlog::logger> make_logger(const std::string& name, const std::filesystem::path& file,
                                            const std::string& level) {
    auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    console->set_level(spdlog::level::from_str(level));
    auto disk = std::make_shared<spdlog::sinks::basic_file_sink_mt>(file.string(), false);
    disk->set_level(spdlog::level::debug);
    auto log = std::make_shared<spdlog::logger>(name, spdlog::sinks_init_list{console, disk});
    log->set_level(spdlog::level::debug);
    log->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
    log->flush_on(spdlog::level::info);
    return log;
}

std::uint64_t splitmix64(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30U)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27U)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31U);
}

std::uint64_t component_seed(const experiment& ex, const component_spec& spec) {
    const auto index = static_cast<std::uint64_t>(&spec - ex.components.data());
    return splitmix64(ex.run.seed ^ splitmix64(index));
}

std::string describe_exit(int status) {
    if (WIFSIGNALED(status)) {
        return fmt::format("was killed by signal {} ({})", WTERMSIG(status), strsignal(WTERMSIG(status)));
    }
    if (WIFEXITED(status)) {
        return WEXITSTATUS(status) == 0 ? "exited" : fmt::format("exited with status {}", WEXITSTATUS(status));
    }
    return fmt::format("ended with wait status {}", status);
}

bool abnormal(int status) {
    return !(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

pid_t spawn(const std::vector<std::string>& args) {
    std::vector<char*> argv;
    for (const auto& a : args) {
        argv.push_back(const_cast<char*>(a.c_str()));
    }
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid < 0) {
        throw std::runtime_error(fmt::format("cannot start a process: {}", std::strerror(errno)));
    }
    if (pid == 0) {
        // Own process group: a terminal's Ctrl-C reaches the root only, which stops children in order.
        setpgid(0, 0);
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) {
            _exit(1);
        }
        execv(argv[0], argv.data());
        _exit(127);
    }
    setpgid(pid, pid);
    return pid;
}

/// Starts the Process workers of a run and watches them: a child that dies is restarted (when its entry
/// asks for it) or fails the run, reported with its component name, pid and signal.
class supervisor {
public:
    supervisor(std::vector<std::string> worker_args, spdlog::logger& log, run_control& control)
        : worker_args_(std::move(worker_args)), log_(log), control_(control) {}
    supervisor(const supervisor&) = delete;
    supervisor& operator=(const supervisor&) = delete;
    ~supervisor() { stop(std::chrono::seconds(0)); }  // never leave a child behind

    void start(const component_spec& spec) {
        children_.push_back({&spec});
        launch(children_.back());
    }

    /// During the run: handles children that ended.
    void poll() {
        for (auto& c : children_) {
            int status = 0;
            if (c.pid <= 0 || waitpid(c.pid, &status, WNOHANG) != c.pid) {
                continue;
            }
            const pid_t pid = std::exchange(c.pid, -1);
            if (!abnormal(status)) {
                log_.warn("{} (process {}) exited before the run ended", c.spec->name(), pid);
            } else if (c.spec->restart_on_failure && c.restarts < c.spec->max_restarts) {
                ++c.restarts;
                log_.warn("{} (process {}) {}; restarting it ({} of {})", c.spec->name(), pid, describe_exit(status),
                          c.restarts, c.spec->max_restarts);
                launch(c);
            } else {
                fail(c, pid, status);
            }
        }
    }

    /// After the stop signal: waits up to `grace` for every child to exit, then kills the rest.
    void stop(std::chrono::duration<double> grace) {
        const auto give_up = clock_type::now() + grace;
        for (auto& c : children_) {
            while (c.pid > 0) {
                int status = 0;
                if (waitpid(c.pid, &status, WNOHANG) == c.pid) {
                    if (abnormal(status)) {
                        fail(c, c.pid, status);
                    }
                    c.pid = -1;
                } else if (clock_type::now() >= give_up) {
                    log_.warn("{} (process {}) did not stop within {} s; killing it", c.spec->name(), c.pid,
                              grace.count());
                    kill(-c.pid, SIGKILL);
                    waitpid(c.pid, &status, 0);
                    c.pid = -1;
                } else {
                    std::this_thread::sleep_for(10ms);
                }
            }
        }
    }

private:
    struct child {
        const component_spec* spec;
        pid_t pid = -1;
        unsigned restarts = 0;
    };

    void launch(child& c) {
        auto args = worker_args_;
        args.insert(args.end(), {"--component", c.spec->path});
        c.pid = spawn(args);
        log_.info("{} started as process {}", c.spec->name(), c.pid);
    }

    void fail(const child& c, pid_t pid, int status) {
        control_.fail(c.spec->name(), fmt::format("its process {} {}", pid, describe_exit(status)));
    }

    std::vector<std::string> worker_args_;
    spdlog::logger& log_;
    run_control& control_;
    std::vector<child> children_;
};

/// True (and the run stopping) once SIGINT or SIGTERM arrived.
bool stopped_by_signal(run_control& control, const run_options& options) {
    const int sig = options.signal != nullptr ? options.signal->load() : 0;
    if (sig != 0) {
        control.request_stop(fmt::format("stop requested by {}", strsignal(sig)));
    }
    return sig != 0;
}

unsigned pool_size(const run_settings& run) {
    return run.threads == 0 ? std::max(1U, std::thread::hardware_concurrency()) : run.threads;
}

/// Polls the things that can end a real-time run until the run is stopping.
template <class Extra>
void watch(run_control& control, const run_options& options, clock_type::time_point start,
           std::optional<double> duration_s, std::vector<communicator*> shared, Extra&& extra) {
    auto next_comm_poll = clock_type::now();
    while (!control.stopping()) {
        std::this_thread::sleep_for(10ms);
        if (stopped_by_signal(control, options)) {
            break;
        }
        const auto now = clock_type::now();
        if (duration_s && now - start >= std::chrono::duration<double>(*duration_s)) {
            control.request_stop("duration reached");
            break;
        }
        if (now >= next_comm_poll) {
            next_comm_poll = now + 50ms;
            for (communicator* c : shared) {
                try {
                    if (c->stop_requested()) {
                        control.request_stop("stop requested through the communicator");
                    }
                } catch (const communicator_error& e) {
                    control.fail(fmt::format("communicator {}", c->describe()), e.what());
                }
            }
        }
        extra();
    }
}

}  // namespace

std::filesystem::path make_run_dir(const run_settings& run) {
    namespace fs = std::filesystem;
    if (!run.out.empty()) {
        if (fs::exists(run.out / "config.json")) {
            throw std::runtime_error(
                fmt::format("{} already holds a run; choose another --out directory or remove it", run.out.string()));
        }
        fs::create_directories(run.out);
        return run.out;
    }
    const fs::path parent = run.runs_root / run.name;
    fs::create_directories(parent);
    const auto stamp = fmt::format("{:%Y-%m-%dT%H-%M-%S}", fmt::localtime(std::time(nullptr)));
    for (int i = 1;; ++i) {
        const fs::path dir = parent / (i == 1 ? stamp : fmt::format("{}-{}", stamp, i));
        if (fs::create_directory(dir)) {
            return dir;
        }
    }
}

int run_root(const experiment& ex, const registry& reg, const run_options& options) {
    const auto dir = make_run_dir(ex.run);
    json resolved = ex.document;
    resolved["run"].erase("out");  // so that the saved config can be run again as it is
    std::ofstream(dir / "config.json") << resolved.dump(2) << '\n';
    auto log = make_logger("maf", dir / "maf.log", options.log_level);
    std::random_device entropy;
    const std::string run_id = fmt::format("{}-{:08x}{:08x}", ex.run.name, entropy(), entropy());
    const bool virtual_clock = ex.run.clock == clock_kind::virtual_time;
    log->info("experiment {}: {} components, {} clock, records in {}", ex.run.name, ex.components.size(),
              virtual_clock ? "virtual" : "realtime", dir.string());

    std::vector<std::unique_ptr<communicator>> comms;
    std::vector<communicator*> shared;
    for (const auto& spec : ex.communicators) {
        comms.push_back(build_communicator(spec, reg, {virtual_clock, run_id, log}));
        try {
            comms.back()->open();
        } catch (const communicator_error& e) {
            log->error("{}", e.what());
            return exit_failure;
        }
        if (comms.back()->crosses_processes()) {
            shared.push_back(comms.back().get());
        }
    }

    run_control control;
    struct local {
        std::unique_ptr<component> target;
        std::unique_ptr<context> ctx;
        task t;
    };
    std::vector<local> locals;
    shared_values values;
    supervisor children({options.executable.string(), "worker", "--run-dir", dir.string(), "--run-id", run_id,
                         "--log-level", options.log_level},
                        *log, control);
    for (const auto& spec : ex.components) {
        if (spec.worker == worker_kind::process) {
            children.start(spec);
            continue;
        }
        auto ctx = std::make_unique<context>(
            *comms[spec.communicator], dir, log, component_seed(ex, spec), spec.id, spec.name(),
            [&control](std::string_view reason) { control.request_stop(std::string(reason)); });
        auto target = build_component(spec, reg, values);
        task t{target.get(), ctx.get(), spec.period};
        locals.push_back({std::move(target), std::move(ctx), t});
    }

    std::vector<task*> tasks;
    for (auto& l : locals) {
        try {
            l.target->init(*l.ctx);
            tasks.push_back(&l.t);
        } catch (const std::exception& e) {
            control.fail(l.ctx->name(), fmt::format("init: {}", e.what()));
            break;
        }
    }

    const auto start = clock_type::now();
    std::vector<communicator*> all_comms;
    for (auto& c : comms) {
        all_comms.push_back(c.get());
    }
    status_publisher status(ex.run.name, "root", tasks.size(), control, all_comms, *log);
    if (!control.stopping()) {
        if (virtual_clock) {
            run_virtual(
                tasks, pool_size(ex.run), control,
                std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(*ex.run.duration_s)),
                [&] {
                    for (auto& c : comms) {
                        c->commit();
                    }
                },
                [&] { return stopped_by_signal(control, options); });
        } else {
            std::optional<realtime_scheduler> scheduler;
            if (!tasks.empty()) {
                scheduler.emplace(tasks, pool_size(ex.run), control, start);
            }
            watch(control, options, start, ex.run.duration_s, shared, [&] {
                children.poll();
                status.poll();
            });
        }
    }
    const std::string reason = control.reason();
    log->log(control.failed() ? spdlog::level::err : spdlog::level::info, "stopping: {}", reason);
    if (!virtual_clock) {
        status.publish(false);
    }

    for (auto* c : shared) {
        try {
            c->request_stop(reason);
        } catch (const communicator_error& e) {
            log->warn("could not send the stop signal: {}", e.what());
        }
    }
    for (auto* t : tasks) {
        try {
            t->target->shutdown(*t->ctx);
        } catch (const std::exception& e) {
            control.fail(t->ctx->name(), fmt::format("shutdown: {}", e.what()));
        }
    }

    // Children stop on the communicator's signal; after the grace period the rest are killed.
    children.stop(std::chrono::duration<double>(ex.run.grace_s));

    std::vector<component_stats> stats;
    for (auto* t : tasks) {
        stats.push_back(stats_of(*t));
    }
    for (auto* c : shared) {
        try {
            for (const auto& e : c->read_all<component_stats>(stats_channel)) {
                stats.push_back(*e.state);
            }
            c->clear();
        } catch (const communicator_error& e) {
            log->warn("could not collect the children's statistics: {}", e.what());
        }
    }
    json summary{{"experiment", ex.run.name},
                 {"reason", control.reason()},
                 {"failed", control.failed()},
                 {"wall_s", std::chrono::duration<double>(clock_type::now() - start).count()},
                 {"components", stats}};
    std::ofstream(dir / "summary.json") << summary.dump(2) << '\n';
    constexpr std::size_t listed = 50;  // beyond this, one line for all (summary.json has every component)
    if (stats.size() <= listed) {
        for (const auto& s : stats) {
            log->info("{}: {} steps, {} overruns ({} periods skipped), longest step {:.3f} ms", s.component, s.steps,
                      s.overruns, s.skipped, s.longest_step_ms);
        }
    } else {
        component_stats all{fmt::format("{} components", stats.size())};
        for (const auto& s : stats) {
            all.steps += s.steps;
            all.overruns += s.overruns;
            all.skipped += s.skipped;
            all.longest_step_ms = std::max(all.longest_step_ms, s.longest_step_ms);
        }
        log->info("{}: {} steps, {} overruns ({} periods skipped), longest step {:.3f} ms; each in summary.json",
                  all.component, all.steps, all.overruns, all.skipped, all.longest_step_ms);
    }
    if (control.failed()) {
        log->error("run failed: {}; records so far are in {}", control.reason(), dir.string());
        return exit_failure;
    }
    log->info("run finished; records in {}", dir.string());
    return exit_ok;
}

int run_child(const std::filesystem::path& run_dir, const std::string& component_path, const std::string& run_id,
              const run_options& options) {
    registry reg;
    register_builtins(reg);
    const auto config_file = run_dir / "config.json";
    const experiment ex = load_experiment(read_json_file(config_file), config_file, {}, reg);
    const auto spec = std::find_if(ex.components.begin(), ex.components.end(),
                                   [&](const auto& s) { return s.path == component_path; });
    if (spec == ex.components.end()) {
        throw std::runtime_error(fmt::format("{} has no component {}", config_file.string(), component_path));
    }
    auto log = make_logger(spec->path, run_dir / "maf.log", options.log_level);
    auto comm = build_communicator(ex.communicators[spec->communicator], reg, {false, run_id, log});
    try {
        comm->open();
    } catch (const communicator_error& e) {
        log->error("{}", e.what());
        return exit_failure;
    }
    run_control control;
    context ctx(*comm, run_dir, log, component_seed(ex, *spec), spec->id, spec->name(), [&](std::string_view reason) {
        control.request_stop(std::string(reason));
        comm->request_stop(reason);
    });
    shared_values shared;
    auto target = build_component(*spec, reg, shared);
    task t{target.get(), &ctx, spec->period};
    bool initialised = false;
    try {
        target->init(ctx);
        initialised = true;
    } catch (const std::exception& e) {
        control.fail(spec->name(), fmt::format("init: {}", e.what()));
    }
    if (initialised) {
        const auto start = clock_type::now();
        const pid_t parent = getppid();
        realtime_scheduler scheduler({&t}, 1, control, start);
        status_publisher status(ex.run.name, spec->path, 1, control, {comm.get()}, *log);
        watch(control, options, start, std::nullopt, {comm.get()}, [&] {
            if (getppid() != parent) {
                control.request_stop("the root process is gone");
            }
            status.poll();
        });
        scheduler.stop();
        try {
            target->shutdown(ctx);
        } catch (const std::exception& e) {
            control.fail(spec->name(), fmt::format("shutdown: {}", e.what()));
        }
    }
    try {
        comm->publish(stats_channel, spec->path, stats_of(t));
    } catch (const communicator_error& e) {
        log->warn("could not report statistics: {}", e.what());
    }
    if (control.failed()) {
        log->error("{}", control.reason());
        return exit_failure;
    }
    return exit_ok;
}

}  // namespace maf
