#pragma once
// What a run says about itself: the live status of a process and the statistics of its components.

#include <chrono>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <spdlog/logger.h>

#include "maf/communicator.hpp"
#include "runtime/scheduler.hpp"

namespace maf {

/// What each component reports when it stops; Process workers send it through the communicator.
struct component_stats {
    static constexpr std::string_view type_name = "maf.component_stats";
    std::string component;
    std::uint64_t steps = 0;
    std::uint64_t overruns = 0;
    std::uint64_t skipped = 0;
    double longest_step_ms = 0;
    std::vector<std::string> notes;  ///< context::note, in order
};
void to_json(json& j, const component_stats& s);
void from_json(const json& j, component_stats& s);

/// Where Process workers leave their `component_stats` for the root.
inline constexpr std::string_view stats_channel = "maf.stats";

/// Real time with worker processes: every process of the run starts its clock at the same moment, once all
/// have built their components, so that none steps (and skips periods) while hundreds are still starting. A
/// worker publishes a `start_signal` here under its process name when it is ready and waits for the root's under
/// "root"; the root publishes that once every worker is ready, and again every second for the processes that
/// start later (a restart, a shard moved to another host), which then start at once.
inline constexpr std::string_view start_channel = "maf.start";
struct start_signal {
    static constexpr std::string_view type_name = "maf.start_signal";
    std::string process;
};
void to_json(json& j, const start_signal& s);
void from_json(const json& j, start_signal& s);

/// The figures of the task that steps `who` (its own, or its block range's), under `who`'s name and notes.
[[nodiscard]] component_stats stats_of(const task& t, const context& who);

/// Logs one line per component, or one for all beyond 50 (summary.json has each).
void log_stats(spdlog::logger& log, const std::vector<component_stats>& stats);

/// Publishes a process's `run_status` (under "root", or a worker's component path) twice a second.
class status_publisher {
public:
    status_publisher(std::string experiment, std::string id, std::size_t components, const run_control& control,
                     std::vector<communicator*> comms, spdlog::logger& log);

    /// Publishes when the period is over.
    void poll();
    void publish(bool running);

private:
    std::string experiment_;
    std::string id_;
    std::size_t components_;
    const run_control& control_;
    std::vector<communicator*> comms_;
    spdlog::logger& log_;
    std::chrono::steady_clock::time_point start_;
    std::chrono::steady_clock::time_point next_;
};

}  // namespace maf
