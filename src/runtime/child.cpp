// The child side of a Process worker: one component of a run, in its own process.

#include <unistd.h>

#include <fmt/format.h>

#include "common.hpp"
#include "runtime/runtime.hpp"
#include "status.hpp"

namespace maf {

namespace {

/// Steps the component in real time until the run stops or the root goes away, then shuts it down.
void run_component(const experiment& ex, const component_spec& spec, component& target, context& ctx,
                   communicator& comm, task& t, run_control& control, const run_options& options) {
    const auto start = std::chrono::steady_clock::now();
    const pid_t parent = getppid();
    realtime_scheduler scheduler({&t}, 1, control, start);
    status_publisher status(ex.run.name, spec.path, 1, control, {&comm}, ctx.log());
    watch(control, options, start, std::nullopt, {&comm}, [&] {
        if (getppid() != parent) {
            control.request_stop("the root process is gone");
        }
        status.poll();
    });
    scheduler.stop();
    try {
        target.shutdown(ctx);
    } catch (const std::exception& e) {
        control.fail(spec.name(), fmt::format("shutdown: {}", e.what()));
    }
}

}  // namespace

int run_child(const std::filesystem::path& run_dir, const std::string& component_path, const std::string& run_id,
              registry& reg, const run_options& options) {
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
    run_services services;
    context ctx(*comm, run_dir, log, identity_of(ex, *spec), services, [&](std::string_view reason) {
        control.request_stop(std::string(reason));
        comm->request_stop(reason);
    });
    shared_values shared;
    auto target = build_component(*spec, reg, shared, ex.run.seed);
    task t{target.get(), &ctx, spec->period};
    bool initialised = false;
    try {
        target->init(ctx);
        initialised = true;
    } catch (const std::exception& e) {
        control.fail(spec->name(), fmt::format("init: {}", e.what()));
    }
    if (initialised) {
        run_component(ex, *spec, *target, ctx, *comm, t, control, options);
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
