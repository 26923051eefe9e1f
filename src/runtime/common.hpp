#pragma once
// What the root process and a Process worker share when they run components.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <spdlog/logger.h>

#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

/// A logger to stderr (at `level`) and to `file` (everything from debug on; none when it is empty).
[[nodiscard]] std::shared_ptr<spdlog::logger> make_logger(const std::string& name, const std::filesystem::path& file,
                                                          const std::string& level);
/// Adds `file` to `log`'s sinks, as make_logger does. Only while no other thread logs through it.
void add_log_file(spdlog::logger& log, const std::filesystem::path& file);

/// The identity a component's context gets: its id, name, period, the experiment and its own seed (from
/// the run's seed and the component's place in the config, so the same in whichever process it runs).
[[nodiscard]] component_identity identity_of(const experiment& ex, const component_spec& spec);

/// The run's communicators, built and opened, by index; those `wanted` leaves out are null (none when it is
/// empty). Throws communicator_error, with how to fix it, when one cannot open.
[[nodiscard]] std::vector<std::unique_ptr<communicator>> open_communicators(
    const experiment& ex, const registry& reg, const communicator_options& options,
    const std::function<bool(std::size_t)>& wanted = {});

/// The communicators `owned` holds, by index (null where it holds none).
[[nodiscard]] std::vector<communicator*> pointers_of(const std::vector<std::unique_ptr<communicator>>& owned);

/// `base / relative`, resolved (symbolic links too), when it lies inside `base`; throws std::runtime_error
/// otherwise. For the paths a root or a host makes of names it was sent.
[[nodiscard]] std::filesystem::path path_under(const std::filesystem::path& base,
                                               const std::filesystem::path& relative);

/// The size of the Thread workers' pool: `run.threads`, or one thread per core.
[[nodiscard]] unsigned pool_size(const run_settings& run);

/// True (and the run stopping) once SIGINT or SIGTERM arrived.
bool stopped_by_signal(run_control& control, const run_options& options);

/// How often `watch` looks: the root often (it ends the run on time and supervises), a worker process less
/// (it only waits for the stop), so that hundreds of workers do not keep the machine busy waking up.
struct watch_periods {
    std::chrono::milliseconds local{10};   ///< signals, the duration, `extra()`
    std::chrono::milliseconds shared{50};  ///< stop requests through the communicators (a round trip each)
};
/// A worker looks for the stop key once a second only: its supervisor (the root, or a host) also sends it SIGTERM
/// at the stop, and on 2 cores hundreds of workers spend much of their time on wakeups and round trips.
inline constexpr watch_periods worker_watch{std::chrono::milliseconds(250), std::chrono::milliseconds(1000)};

/// Polls what can end a real-time run (a signal, the duration, a stop through a communicator that crosses
/// processes, a lost communicator), and calls `extra()` each time, until the run is stopping.
template <class Extra>
void watch(run_control& control, const run_options& options, std::chrono::steady_clock::time_point start,
           std::optional<double> duration_s, const std::vector<communicator*>& shared, Extra&& extra,
           watch_periods periods = {});

/// One poll of `shared`'s stop signals (part of `watch`).
void poll_stop_requests(run_control& control, const std::vector<communicator*>& shared);

template <class Extra>
void watch(run_control& control, const run_options& options, std::chrono::steady_clock::time_point start,
           std::optional<double> duration_s, const std::vector<communicator*>& shared, Extra&& extra,
           watch_periods periods) {
    auto next_comm_poll = std::chrono::steady_clock::now();
    while (!control.stopping()) {
        std::this_thread::sleep_for(periods.local);
        if (stopped_by_signal(control, options)) {
            break;
        }
        const auto now = std::chrono::steady_clock::now();
        if (duration_s && now - start >= std::chrono::duration<double>(*duration_s)) {
            control.request_stop("duration reached");
            break;
        }
        if (now >= next_comm_poll) {
            next_comm_poll = now + periods.shared;
            poll_stop_requests(control, shared);
        }
        extra();
    }
}

}  // namespace maf
