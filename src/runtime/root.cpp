// The root process of a run: the run directory, the communicators, the Thread components on the clock,
// the supervised Process workers, the stop and the summary.

#include <ctime>
#include <map>
#include <random>
#include <set>

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <fmt/ranges.h>

#include "common.hpp"
#include "hosts.hpp"
#include "liveness.hpp"
#include "local.hpp"
#include "maf/record_file.hpp"
#include "maf/timing.hpp"
#include "runtime/runtime.hpp"
#include "status.hpp"
#include "supervisor.hpp"
#include "watchdog.hpp"

namespace maf {

namespace {

using clock_type = std::chrono::steady_clock;

/// What a run needs before its directory is made: its id, its log (on the terminal until then) and its
/// communicators, open. A backend that cannot be reached is a start-up error: no run directory is made.
struct run_start {
    std::string run_id;
    std::shared_ptr<spdlog::logger> log;
    std::vector<std::unique_ptr<communicator>> comms;
};

class root_run {
public:
    root_run(const experiment& ex, const registry& reg, const run_options& options, run_start start)
        : ex_(ex),
          reg_(reg),
          options_(options),
          dir_(make_run_dir(ex.run)),
          virtual_clock_(ex.run.clock == clock_kind::virtual_time),
          summary_(dir_ / "summary.json"),
          log_(std::move(start.log)),
          run_id_(std::move(start.run_id)),
          comms_(std::move(start.comms)) {
        write_config();
        reserve_summary();
        add_log_file(*log_, dir_ / "maf.log");
        for (const auto& c : comms_) {
            if (c->crosses_processes()) {
                shared_.push_back(c.get());
            }
        }
        log_->info("experiment {}: {} components, {} clock, records in {}", ex.run.name, ex.components.size(),
                   virtual_clock_ ? "virtual" : "realtime", dir_.string());
        if (!ex.run.duration_s) {
            log_->info("no duration: it runs until Ctrl-C, or until a component stops it (--duration S sets one)");
        }
    }

    [[nodiscard]] const std::filesystem::path& dir() const noexcept { return dir_; }

    int run() {
        supervisor children(options_.executable, dir_, run_id_, options_.log_level, *log_, control_);
        for (const auto& p : ex_.processes) {
            if (p.host.empty()) {
                children.start(p);
            }
        }
        std::optional<remote_hosts> hosts;
        try {
            hosts.emplace(ex_, pointers_of(comms_), run_id_, dir_, *log_, control_);
            hosts->start(options_.log_level);
        } catch (const std::exception& e) {
            control_.fail("the hosts", e.what());
        }
        worker_liveness liveness(ex_, pointers_of(comms_), control_);
        local_components locals(local_settings());
        locals.init();
        auto start = clock_type::now();
        const double cpu_start = process_cpu_s();
        status_publisher status(ex_.run.name, "root", locals.size(), control_, pointers_of(comms_), *log_);
        stop_watchdog watchdog(control_, options_, std::chrono::duration<double>(ex_.run.grace_s), locals.tasks(), [&] {
            send_stop();
            // No statistics: the threads that wrote them are not joined (the stuck one cannot be).
            static_cast<void>(write_summary({}, start, process_cpu_s() - cpu_start));
            log_->error("run failed: {}; records so far are in {}", control_.reason(), dir_.string());
            log_->flush();
        });
        if (!control_.stopping()) {
            run_clock(
                locals, start,
                [&] {
                    children.poll();
                    if (hosts) {
                        hosts->poll();
                    }
                    liveness.poll();
                },
                status);
        }
        log_->log(control_.failed() ? spdlog::level::err : spdlog::level::info, "stopping: {}", control_.reason());
        status.publish(false);
        send_stop();
        locals.shutdown();
        watchdog.stand_down();
        // Children stop on the communicator's signal; after the grace period the rest are killed.
        children.stop(std::chrono::duration<double>(ex_.run.grace_s));
        if (hosts) {
            hosts->stop(std::chrono::duration<double>(ex_.run.grace_s));
        }
        if (!write_summary(collect_stats(locals), start, process_cpu_s() - cpu_start)) {
            return exit_failure;
        }
        if (control_.failed()) {
            log_->error("run failed: {}; records so far are in {}", control_.reason(), dir_.string());
            return exit_failure;
        }
        log_->info("run finished; records in {}", dir_.string());
        return exit_ok;
    }

private:
    /// The resolved config, so that the run can be repeated as it is.
    void write_config() const {
        json resolved = ex_.document;
        resolved["run"].erase("out");
        write_record(dir_ / "config.json", resolved.dump(2) + '\n');
    }

    /// Until the run ends, summary.json says it has not finished (a killed run keeps saying so), and the disk
    /// space the final summary needs is set aside, so that a disk the records fill can still take it.
    void reserve_summary() {
        const json unfinished{{"experiment", ex_.run.name},
                              {"finished", false},
                              {"reason", "the run has not finished: it is running, or it was killed"}};
        summary_.append(unfinished.dump(2) + '\n');
        constexpr std::uint64_t per_component = 256;  // a component's statistics take about 150 bytes
        summary_.reserve(4096 + per_component * ex_.components.size());
    }

    [[nodiscard]] local_components::settings local_settings() {
        local_components::settings s;
        s.ex = &ex_;
        s.reg = &reg_;
        for (const auto& spec : ex_.components) {
            if (spec.worker == worker_kind::thread) {
                s.specs.push_back(&spec);
            }
        }
        s.comms = pointers_of(comms_);
        s.virtual_clock = virtual_clock_;
        s.dir = dir_;
        s.log = log_;
        s.control = &control_;
        // At once to the other processes too: under the virtual clock they stop after the same tick.
        s.request_stop = [this](std::string_view reason) {
            control_.request_stop(std::string(reason));
            for (auto* c : shared_) {
                c->request_stop(reason);
            }
        };
        return s;
    }

    /// `start` becomes the moment the clock started; `supervise` watches the worker processes and the hosts.
    template <class Supervise>
    void run_clock(local_components& locals, clock_type::time_point& start, Supervise&& supervise,
                   status_publisher& status) {
        if (virtual_clock_) {
            // Between ticks: the viewer's tick rate and run state come from the status, as in real time.
            run_virtual_processes(locals, [&] {
                supervise();
                status.poll();
            });
            return;
        }
        std::vector<communicator*> gates;  // the communicators of the worker processes
        for (const auto& p : ex_.processes) {
            communicator* c = comms_[p.components.front()->communicator].get();
            if (std::find(gates.begin(), gates.end(), c) == gates.end()) {
                gates.push_back(c);
            }
        }
        if (!open_start_gate(gates, supervise)) {
            return;
        }
        start = clock_type::now();
        std::optional<realtime_scheduler> scheduler;
        if (!locals.tasks().empty()) {
            scheduler.emplace(locals.realtime_cohorts(), pool_size(ex_.run), control_, start);
        }
        auto next_go = start + std::chrono::seconds(1);
        watch(control_, options_, start, ex_.run.duration_s, shared_, [&] {
            supervise();
            status.poll();
            if (clock_type::now() >= next_go) {  // again, for the processes started later
                next_go += std::chrono::seconds(1);
                static_cast<void>(open_start_gate(gates, supervise, false));
            }
        });
    }

    /// Waits (supervising) until every worker process said it is ready through `gates`, then tells them to start
    /// (see `start_channel`). False when the run stopped first.
    template <class Supervise>
    /// With `wait` false it only says go again.
    bool open_start_gate(const std::vector<communicator*>& gates, Supervise&& supervise, bool wait = true) {
        if (gates.empty()) {
            return true;
        }
        try {
            const auto began = clock_type::now();
            auto next_word = began + std::chrono::seconds(5);
            for (std::size_t ready = 0; wait && ready < ex_.processes.size();) {
                std::set<std::string> names;
                for (auto* c : gates) {
                    for (const auto& e : c->read_all<start_signal>(start_channel)) {
                        names.insert(e.id);
                    }
                }
                ready = static_cast<std::size_t>(std::count_if(ex_.processes.begin(), ex_.processes.end(),
                                                               [&](const auto& p) { return names.contains(p.name); }));
                if (ready == ex_.processes.size()) {
                    break;
                }
                supervise();
                if (stopped_by_signal(control_, options_) || control_.stopping()) {
                    return false;
                }
                if (clock_type::now() >= next_word) {
                    next_word += std::chrono::seconds(10);
                    log_->info("waiting for worker processes to start: {} of {} ready", ready, ex_.processes.size());
                }
                std::this_thread::sleep_for(std::chrono::milliseconds(50));
            }
            for (auto* c : gates) {
                c->publish(start_channel, "root", start_signal{"root"});
            }
            if (wait) {
                log_->info("{} worker processes ready after {:.1f} s; the clock starts", ex_.processes.size(),
                           seconds_since(began));
            }
            return true;
        } catch (const communicator_error& e) {
            control_.fail("the start of the worker processes", e.what());
            return false;
        }
    }

    /// The virtual clock, in lock step with the worker processes (if any) through the tick barrier of the
    /// communicator they share.
    template <class Supervise>
    void run_virtual_processes(local_components& locals, Supervise&& supervise) {
        std::unique_ptr<tick_barrier> barrier;
        if (!ex_.processes.empty()) {
            communicator& shared = *comms_[ex_.processes.front().components.front()->communicator];
            barrier = shared.make_barrier("tick", 1 + ex_.processes.size());
        }
        const auto dead = [&] {
            supervise();
            return stopped_by_signal(control_, options_) || control_.failed();
        };
        run_virtual_clock(
            ex_, locals, barrier.get(), control_,
            [&] {
                if (barrier) {
                    poll_stop_requests(control_, shared_);  // a component of a worker asked for it last tick
                }
                return dead();
            },
            [&] { return !dead(); }, ex_.run.speed);
        if (barrier) {
            try {
                barrier->abandon();  // workers still waiting for this process stop waiting
            } catch (const communicator_error& e) {
                log_->warn("could not release the workers from the tick barrier: {}", e.what());
            }
        }
    }

    /// Sends the stop to other processes.
    void send_stop() {
        for (auto* c : shared_) {
            try {
                c->request_stop(control_.reason());
            } catch (const communicator_error& e) {
                log_->warn("could not send the stop signal: {}", e.what());
            }
        }
    }

    /// This process's components, and what the workers reported through the communicators.
    std::vector<component_stats> collect_stats(const local_components& locals) {
        std::vector<component_stats> stats = locals.stats();
        for (auto* c : shared_) {
            try {
                for (const auto& e : c->read_all<component_stats>(stats_channel)) {
                    stats.push_back(*e.state);
                }
                c->clear();
            } catch (const communicator_error& e) {
                log_->warn("could not collect the children's statistics: {}", e.what());
            }
        }
        return stats;
    }

    /// CPU time of every thread of this process so far: with `wall_s`, how loaded the machine was.
    static double process_cpu_s() {
        timespec t{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
        return static_cast<double>(t.tv_sec) + static_cast<double>(t.tv_nsec) * 1e-9;
    }

    /// False when the summary could not be written (said in the log).
    [[nodiscard]] bool write_summary(const std::vector<component_stats>& stats, clock_type::time_point start,
                                     double cpu_s) {
        json summary{{"experiment", ex_.run.name},
                     {"finished", true},
                     {"reason", control_.reason()},
                     {"failed", control_.failed()},
                     {"wall_s", seconds_since(start)},
                     {"cpu_s", cpu_s},
                     {"components", stats}};
        // A component whose statistics never came (its process died, the communicator was lost) is listed too.
        std::set<std::string> reported;
        for (const auto& st : stats) {
            reported.insert(st.component);
        }
        json unreported = json::array();
        for (const auto& spec : ex_.components) {
            if (!reported.contains(spec.name())) {
                unreported.push_back(spec.name());
            }
        }
        summary["unreported"] = unreported;
        if (!unreported.empty()) {
            log_->warn(
                "{} components reported no statistics (listed in summary.json under \"unreported\"), the "
                "first: {}",
                unreported.size(), unreported.front().get<std::string>());
        }
        log_stats(*log_, stats);
        try {
            summary_.replace(summary.dump(2) + '\n');
        } catch (const record_error& e) {
            log_->error("{}; it still says the run has not finished", e.what());
            return false;
        }
        return true;
    }

    const experiment& ex_;
    const registry& reg_;
    const run_options& options_;
    std::filesystem::path dir_;
    bool virtual_clock_;
    record_file summary_;
    std::shared_ptr<spdlog::logger> log_;
    std::string run_id_;
    run_control control_;
    std::vector<std::unique_ptr<communicator>> comms_;
    std::vector<communicator*> shared_;  // the communicators that cross processes
};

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
        fs::path dir = parent / (i == 1 ? stamp : fmt::format("{}-{}", stamp, i));
        if (fs::create_directory(dir)) {
            return dir;
        }
    }
}

int run_root(const experiment& ex, const registry& reg, const run_options& options) {
    if (!is_log_level(options.log_level)) {  // before the run directory is made
        throw config_error("log_level",
                           fmt::format("one of {}, not \"{}\"", fmt::join(log_levels, ", "), options.log_level));
    }
    run_start start;
    std::random_device entropy;
    start.run_id = fmt::format("{}-{:08x}{:08x}", ex.run.name, entropy(), entropy());
    start.log = make_logger("maf", {}, options.log_level);
    try {
        start.comms = open_communicators(ex, reg, {start.run_id, start.log});
    } catch (const communicator_error& e) {
        start.log->error("{}; nothing was started", e.what());
        return exit_config_error;
    }
    root_run root(ex, reg, options, std::move(start));
    if (options.run_dir != nullptr) {
        *options.run_dir = root.dir();
    }
    return root.run();
}

}  // namespace maf
