// The child side of a Process worker: one process of a run, hosting one component or a shard of an entry.

#include <unistd.h>

#include <thread>

#include <fmt/format.h>

#include "common.hpp"
#include "liveness.hpp"
#include "local.hpp"
#include "runtime/runtime.hpp"
#include "status.hpp"
#include "watchdog.hpp"

namespace maf {

namespace {

/// The worker's side of the start (see `start_channel`): says it is ready, then waits for the root's word. False
/// when the run stopped first.
template <class KeepWaiting>
bool wait_for_start(communicator& comm, const std::string& process, run_control& control, KeepWaiting&& keep_waiting) {
    try {
        comm.publish(start_channel, process, start_signal{process});
        while (!comm.read<start_signal>(start_channel, "root")) {
            poll_stop_requests(control, {&comm});
            if (control.stopping() || !keep_waiting()) {
                return false;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        return true;
    } catch (const communicator_error& e) {
        control.fail(fmt::format("communicator {}", comm.describe()), e.what());
        return false;
    }
}

/// Steps the components until the run stops or the root goes away, then shuts them down.
void run_components(const experiment& ex, const process_spec& spec, local_components& locals,
                    const std::vector<communicator*>& comms, run_control& control, const run_options& options,
                    spdlog::logger& log) {
    const pid_t parent = getppid();
    const auto orphaned = [&] {
        if (getppid() == parent) {
            return false;
        }
        control.request_stop("the root process is gone");
        return true;
    };
    if (ex.run.clock == clock_kind::virtual_time) {
        const auto barrier = comms.front()->make_barrier("tick", 1 + ex.processes.size());
        run_virtual_clock(
            ex, locals, barrier.get(), control,
            [&] {
                poll_stop_requests(control, comms);
                return stopped_by_signal(control, options) || orphaned();
            },
            [&] { return !stopped_by_signal(control, options) && !orphaned(); });
    } else if (wait_for_start(*comms.front(), spec.name, control,
                              [&] { return !stopped_by_signal(control, options) && !orphaned(); })) {
        const auto start = std::chrono::steady_clock::now();
        realtime_scheduler scheduler(locals.realtime_cohorts(), pool_size(ex.run), control, start);
        status_publisher status(ex.run.name, spec.name, locals.size(), control, comms, log);
        watch(
            control, options, start, std::nullopt, comms,
            [&] {
                static_cast<void>(orphaned());
                status.poll();
            },
            worker_watch);
        scheduler.stop();
    }
    locals.shutdown();
}

}  // namespace

int run_child(const std::filesystem::path& run_dir, const std::string& process_name, const std::string& run_id,
              registry& reg, const run_options& options) {
    const auto config_file = run_dir / "config.json";
    const experiment ex =
        load_experiment(read_json_file(config_file), config_file, {}, reg, component_checks::layout_only);
    const auto spec =
        std::find_if(ex.processes.begin(), ex.processes.end(), [&](const auto& p) { return p.name == process_name; });
    if (spec == ex.processes.end()) {
        throw std::runtime_error(fmt::format("{} has no worker process {}", config_file.string(), process_name));
    }
    auto log = make_logger(spec->name, run_dir / "maf.log", options.log_level);
    // Every component of a process shares one communicator (the entry's).
    const std::size_t used = spec->components.front()->communicator;
    std::vector<std::unique_ptr<communicator>> comms;
    try {
        comms = open_communicators(ex, reg, {run_id, log}, [used](std::size_t i) { return i == used; });
    } catch (const communicator_error& e) {
        log->error("{}", e.what());
        return exit_failure;
    }
    communicator* comm = comms[used].get();
    const worker_heartbeat heartbeat(*comm, spec->name, *log);
    run_control control;
    local_components::settings s;
    s.ex = &ex;
    s.reg = &reg;
    s.specs = spec->components;
    s.comms = pointers_of(comms);
    s.virtual_clock = ex.run.clock == clock_kind::virtual_time;
    s.dir = run_dir;
    s.log = log;
    s.control = &control;
    s.request_stop = [&](std::string_view reason) {
        control.request_stop(std::string(reason));
        comm->request_stop(reason);
    };
    local_components locals(s);
    locals.init();
    {
        // Sooner than the root's grace, so that the worker names its stuck step before its supervisor kills it.
        stop_watchdog watchdog(control, options, std::chrono::duration<double>(0.8 * ex.run.grace_s), locals.tasks(),
                               [&] {
                                   log->error("{}", control.reason());
                                   log->flush();
                               });
        if (!control.stopping()) {
            run_components(ex, *spec, locals, {comm}, control, options, *log);
        }
    }
    try {
        cohort_publisher stats(*comm);  // in one round trip
        auto& out = stats.add_member();
        for (const auto& st : locals.stats()) {
            out.publish(stats_channel, st.component, st);
        }
        stats.commit();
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
