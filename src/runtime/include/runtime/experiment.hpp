#pragma once
// An experiment file, parsed and checked: everything the runtime needs before it starts anything.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "maf/component.hpp"
#include "maf/registry.hpp"

namespace maf {

enum class clock_kind { realtime, virtual_time };
enum class worker_kind { thread, process };

/// Run-level settings: the `run` object of a config, overridden by the command line.
struct run_settings {
    clock_kind clock = clock_kind::realtime;
    std::optional<double> duration_s;  ///< none: until Ctrl-C or a component stops the run
    std::uint64_t seed = 0;
    std::string name;           ///< the experiment's name; default: the config file's stem
    std::filesystem::path out;  ///< exact run directory; default: runs/<name>/<timestamp>
    std::filesystem::path runs_root = "runs";
    unsigned threads = 0;  ///< Thread-worker pool size; 0: one per core
    /// Steps the copies of a `count` entry whose class is block_steppable as blocks (docs/kernel.md); false:
    /// each copy on its own, the reference path. The records are the same either way.
    bool blocks = true;
    /// Under the virtual clock, simulated seconds per wall second, for watching a run (1: real time); none: as
    /// fast as the CPU allows. The records are the same either way.
    std::optional<double> speed;
    double grace_s = 5.0;            ///< how long stopping components get before they are killed
    double host_timeout_s = 10.0;    ///< how long the root waits for the hosts an experiment names
    double worker_timeout_s = 10.0;  ///< how long a worker process may go unheard before the run fails
    /// Where the root finds the key that signs the jobs it sends to hosts (docs/security.md): a file, else an
    /// environment variable.
    std::filesystem::path job_key_file;
    std::string job_key_env = "MAF_JOB_KEY";
    /// Where files that components' configs name are found (Python modules): the experiment file's folder,
    /// written into the resolved config so that Process workers find the same files.
    std::filesystem::path folder;
};

/// Command-line overrides; they are written into the resolved config.
struct run_overrides {
    std::optional<std::string> clock;
    std::optional<double> duration_s;
    std::optional<std::uint64_t> seed;
    std::optional<std::filesystem::path> out;
    std::optional<unsigned> threads;
    std::optional<double> speed;
    std::vector<json> log_handlers;  ///< added unless the experiment has one of the same class (`--viewer`)
};

struct communicator_spec {
    std::string class_name;
    json config;
    std::string path;  ///< JSON path of its config, for errors
    bool crosses_processes = false;
    bool has_barrier = false;     ///< it can make a tick barrier (communicator::make_barrier)
    bool has_rendezvous = false;  ///< hosts can meet through it (communicator::make_rendezvous)
};

struct component_spec {
    kind what = kind::agent;
    std::string path;  ///< "agents[0]"
    std::string class_name;
    int dimensions = 0;  ///< registration::dimensions of its class
    worker_kind worker = worker_kind::thread;
    bool restart_on_failure = false;
    unsigned max_restarts = 3;
    json config;                   ///< params.config
    std::string controller_class;  ///< empty: none
    json controller_config;
    std::size_t communicator = 0;  ///< index into experiment::communicators
    std::string id;
    std::chrono::nanoseconds period{};
    copy_info copy;  ///< which copy of its entry (an entry with `count` makes several)
    /// The worker process that hosts it: empty for a Thread worker; its path, or for an entry spread over
    /// `processes` shards, "agents[0] shard 2 of 4".
    std::string process;
    /// Where that process runs: empty for this machine, a host's name (`maf host --name`), or "*" for any
    /// host that joined.
    std::string host;
    std::filesystem::path folder;  ///< the experiment's folder (run_settings::folder)

    /// `agents[0] (HelloWorldAgent "A")`.
    [[nodiscard]] std::string name() const;
};

/// What a run of an experiment will hold in memory, estimated when it is loaded (docs/configuration.md,
/// "Memory"): the components' own estimates (component::memory_bytes) and a base for each, the config held by
/// every process, and the processes themselves.
struct memory_estimate {
    std::uint64_t bytes = 0;
    std::string largest;  ///< the class that needs the most, e.g. "20000 VirtualDrone2D at 4.0 MiB each"
};

/// What the components of worker processes publish, which crosses processes through their communicator.
struct traffic_estimate {
    double bytes_per_s = 0;
    std::string publishers;  ///< a class that publishes it, e.g. "VirtualDrone2D"
};

/// One worker process of a run and the components it hosts, in config order.
struct process_spec {
    std::string name;  ///< component_spec::process
    std::vector<const component_spec*> components;
    bool restart_on_failure = false;
    unsigned max_restarts = 3;
    std::string host;  ///< component_spec::host

    /// `agents[0]#3 (VirtualDrone2D "d3")`, or for a shard `agents[0] shard 2 of 4 (250 components:
    /// agents[0]#250 (...) to agents[0]#499 (...))`.
    [[nodiscard]] std::string describe() const;
};

struct experiment {
    std::filesystem::path source;
    json document;  ///< the resolved config: overrides applied, plugin paths absolute
    run_settings run;
    std::vector<std::filesystem::path> plugins;
    std::vector<communicator_spec> communicators;
    std::vector<component_spec> components;
    memory_estimate memory;
    traffic_estimate process_traffic;     ///< with component_checks::build_each
    std::vector<process_spec> processes;  ///< the worker processes, in config order (point into `components`)

    experiment() = default;
    experiment(const experiment&) = delete;  // `processes` points into `components`
    experiment& operator=(const experiment&) = delete;
    experiment(experiment&&) noexcept = default;
    experiment& operator=(experiment&&) noexcept = default;
};

/// The most components an experiment may have, in all: a million drones took all 23 GB of a 24 GB machine.
inline constexpr unsigned max_components = 200'000;

/// Whether `name` may name an experiment, a run or a host: 1 to `longest` letters, digits, '.', '_' and '-', not
/// beginning with '.' or '-' (so never "..", a path or an option). Hosts and the root make directories and files
/// of such names.
[[nodiscard]] bool is_plain_name(std::string_view name, std::size_t longest = 100) noexcept;
/// `text` (a file's stem) made a plain name: what is not allowed in one becomes '_' (an experiment's default name).
[[nodiscard]] std::string plain_name_of(std::string text);

/// Throws config_error when `ex.memory` exceeds what this machine has available (MemAvailable of
/// /proc/meminfo; no check where it cannot be read), saying what needs the memory.
void check_memory(const experiment& ex);
/// "1.5 GiB", "340 MiB", "12 KiB".
[[nodiscard]] std::string format_bytes(std::uint64_t bytes);

/// How much `load_experiment` checks of the components.
enum class component_checks {
    build_each,  ///< every component built once from its config (and discarded), its memory estimated
    /// their classes, layout and periods only: for a worker process or a host, whose root built every component
    /// already (with one process per drone, each building every drone made N x N constructions)
    layout_only,
};

/// Parses and checks a whole experiment: plugins are loaded into `reg`, every communicator is built once from
/// its config (and discarded), and with `component_checks::build_each` every component too, so that every
/// config error is found now. Throws config_error (or std::runtime_error for a plugin that cannot load).
[[nodiscard]] experiment load_experiment(json document, const std::filesystem::path& source,
                                         const run_overrides& overrides, registry& reg,
                                         component_checks checks = component_checks::build_each);

/// The period of the agents flown by `controller_class`, which must all have the same (`who` names them in
/// the error: "every drone that learns"). Throws config_error when they differ or there is none.
[[nodiscard]] std::chrono::nanoseconds agents_period(const experiment& ex, std::string_view controller_class,
                                                     std::string_view who);

/// The dimensions (2 or 3, registration::dimensions) in which the agents flown by `controller_class` move, which
/// must all be the same: one network, or one environment's spaces, serves them all. An agent class that does not
/// say counts as 2D. Throws config_error when they differ or there is none.
[[nodiscard]] int agents_dimensions(const experiment& ex, std::string_view controller_class, std::string_view who);

/// Builds one component (and its controller) from its spec.
[[nodiscard]] std::unique_ptr<component> build_component(const component_spec& spec, const registry& reg,
                                                         shared_values& shared, std::uint64_t run_seed);

/// Builds one communicator from its spec.
[[nodiscard]] std::unique_ptr<communicator> build_communicator(const communicator_spec& spec, const registry& reg,
                                                               const communicator_options& options);

}  // namespace maf
