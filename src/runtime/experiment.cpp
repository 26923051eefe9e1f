#include "runtime/experiment.hpp"
#include "maf/experiment_document.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "maf/csv.hpp"
#include "maf/errors.hpp"
#include "signing.hpp"

namespace maf {

namespace {

/// What is_plain_name accepts, for messages.
constexpr std::string_view plain_name_rule = "1 to 100 letters, digits, '.', '_' or '-', not beginning with '.' or '-'";

constexpr std::array<std::pair<std::string_view, kind>, 3> component_sections{
    {{"environments", kind::environment}, {"agents", kind::agent}, {"log_handlers", kind::log_handler}}};

/// A run's own directory: new, or empty. Records mixed with foreign files (or written into `/`) help no one,
/// and an empty --out must not fall back to runs/ silently.
void check_out(config_reader& r, const std::filesystem::path& out) {
    namespace fs = std::filesystem;
    r.check(!out.empty(), "out", "must name a directory (leave it out to write under run.runs_root)");
    std::error_code ec;
    if (fs::exists(out, ec)) {
        r.check(fs::is_directory(out, ec), "out", fmt::format("{} is a file, not a directory", out.string()));
        r.check(!fs::exists(out / "config.json", ec), "out",
                fmt::format("{} already holds a run; choose another directory or remove it", out.string()));
        r.check(fs::is_empty(out, ec) && !ec, "out",
                fmt::format("{} is not empty; choose a new or an empty directory, so that the run's records are "
                            "not mixed with other files",
                            out.string()));
        return;
    }
    fs::path parent = fs::absolute(out).parent_path();
    while (!fs::exists(parent, ec) && parent.has_relative_path()) {
        parent = parent.parent_path();
    }
    r.check(fs::is_directory(parent, ec) && access(parent.c_str(), W_OK) == 0, "out",
            fmt::format("cannot make {}: {} is not a directory this user may write in", out.string(), parent.string()));
}

constexpr double min_delay_ms = 0.01;
constexpr double max_delay_ms = 86'400'000;
constexpr double max_duration_s = 1e8;
constexpr unsigned max_threads = 1024;

std::string index_path(std::string_view section, std::size_t i) {
    return fmt::format("{}[{}]", section, i);
}

const registration& find_class(const registry& reg, kind what, const std::string& name, const std::string& path) {
    if (const auto* r = reg.find(what, name)) {
        return *r;
    }
    std::vector<std::string> known = reg.names(what);
    std::string message = fmt::format("unknown {} class \"{}\"", to_string(what), name);
    const std::string close = closest_match(name, known);
    for (kind other : {kind::agent, kind::controller, kind::environment, kind::log_handler, kind::communicator}) {
        if (other != what && reg.find(other, name) != nullptr) {
            message += fmt::format(" ({} is a {}, not a {})", name, to_string(other), to_string(what));
        }
    }
    message += close.empty() ? "." : fmt::format("; did you mean \"{}\"?", close);
    message += fmt::format(" Known {} classes: {}", to_string(what), fmt::join(known, ", "));
    throw config_error(path, message);
}

/// `{class_name, params: {config}}` as used for controllers and communicators.
struct class_ref {
    std::string class_name;
    json config;
    std::string config_path;
};

/// `params.config` of an entry: an object, or {} when absent.
json config_of(config_reader& params) {
    const json* c = params.raw("config");
    if (c == nullptr) {
        return json::object();
    }
    params.check(c->is_object(), "config", "expected an object, found " + describe(*c));
    return *c;
}

std::optional<class_ref> read_class_ref(config_reader& parent, std::string_view key) {
    if (parent.raw(key) == nullptr) {
        return std::nullopt;
    }
    config_reader r = parent.object(key);
    class_ref ref{r.required<std::string>("class_name"), json::object(), r.path_of("params") + ".config"};
    config_reader params = r.object("params");
    ref.config = config_of(params);
    return ref;
}

}  // namespace

std::string plain_name_of(std::string stem) {
    stem.resize(std::min<std::size_t>(stem.size(), 100));
    for (std::size_t i = 0; i < stem.size(); ++i) {
        const auto c = static_cast<unsigned char>(stem[i]);
        const bool allowed = std::isalnum(c) != 0 || c == '_' || (i > 0 && (c == '.' || c == '-'));
        stem[i] = allowed ? stem[i] : '_';
    }
    return stem.empty() ? "experiment" : stem;
}

namespace {

run_settings read_run(config_reader& top, const std::filesystem::path& source) {
    config_reader r = top.object("run");
    run_settings s;
    const auto clock = r.optional<std::string>("clock", "realtime");
    r.check(clock == "realtime" || clock == "virtual", "clock",
            fmt::format("expected \"realtime\" or \"virtual\", found \"{}\"", clock));
    s.clock = clock == "virtual" ? clock_kind::virtual_time : clock_kind::realtime;
    if (auto d = r.maybe<double>("duration")) {
        r.check(*d > 0 && *d <= max_duration_s, "duration",
                fmt::format("must be greater than 0 and at most {:g} seconds (about 3 years), found {}", max_duration_s,
                            *d));
        s.duration_s = d;
    }
    s.seed = r.optional<std::uint64_t>("seed", 0);
    s.name = r.optional<std::string>("name", plain_name_of(source.stem().string()));
    r.check(is_plain_name(s.name), "name",
            fmt::format("must be {} (it names directories), found \"{}\"", plain_name_rule, s.name));
    s.out = r.optional<std::string>("out", "");
    if (r.raw("out") != nullptr) {
        check_out(r, s.out);
    }
    s.runs_root = r.optional<std::string>("runs_root", "runs");
    s.threads = r.optional<unsigned>("threads", 0);
    r.check(s.threads <= max_threads, "threads",
            fmt::format("must be at most {} (0: one per core), found {}", max_threads, s.threads));
    s.blocks = r.optional<bool>("blocks", true);
    if (auto speed = r.maybe<double>("speed")) {
        r.check(*speed > 0, "speed", fmt::format("must be greater than 0 (1: real time), found {}", *speed));
        r.check(s.clock == clock_kind::virtual_time, "speed",
                "paces the virtual clock; a realtime run runs in real time already (remove it, or --clock virtual)");
        s.speed = speed;
    }
    s.grace_s = r.positive("grace_s", 5.0);
    s.host_timeout_s = r.positive("host_timeout_s", 10.0);
    s.worker_timeout_s = r.positive("worker_timeout_s", 10.0);
    r.check(s.worker_timeout_s >= 2, "worker_timeout_s",
            fmt::format("must be at least 2 seconds (a heartbeat comes every second), found {:g}", s.worker_timeout_s));
    s.job_key_file = r.optional<std::string>("job_key_file", "");
    s.job_key_env = r.optional<std::string>("job_key_env", "MAF_JOB_KEY");
    s.folder = r.optional<std::string>(
        "folder", (source.empty() ? std::filesystem::current_path() : std::filesystem::absolute(source).parent_path())
                      .lexically_normal()
                      .string());
    if (!s.job_key_file.empty() && s.job_key_file.is_relative()) {
        s.job_key_file = s.folder / s.job_key_file;
    }
    if (s.clock == clock_kind::virtual_time && !s.duration_s) {
        throw config_error("run.duration",
                           "the virtual clock needs a duration in simulated seconds (set run.duration or --duration)");
    }
    return s;
}

json apply_overrides(json doc, const run_overrides& o) {
    experiment_document edit(std::move(doc));
    if (o.clock) {
        edit.set_clock(*o.clock);
    }
    if (o.duration_s) {
        edit.set_duration(*o.duration_s);
    }
    if (o.seed) {
        edit.set_seed(*o.seed);
    }
    if (o.out) {
        edit.set_out(*o.out);
    }
    if (o.threads) {
        edit.set_threads(*o.threads);
    }
    if (o.speed) {
        edit.set_speed(*o.speed);
    }
    for (const auto& handler : o.log_handlers) {
        edit.add_log_handler(handler);
    }
    return std::move(edit).take();
}

/// The id of copy `k` of an entry: `{i}` in the `agent_id` pattern replaced by k. An entry of more than one
/// copy needs the `{i}`, so that its copies have different ids.
std::string copy_id(const std::string& pattern, std::size_t k) {
    std::string id = pattern;
    for (auto at = id.find("{i}"); at != std::string::npos; at = id.find("{i}", at)) {
        id.replace(at, 3, std::to_string(k));
    }
    return id;
}

/// Top-level communicators give the defaults, by class; the first is the default of the components that
/// name none.
struct communicator_defaults {
    std::map<std::string, communicator_spec> by_class;
    std::string first;
};

communicator_defaults read_communicators(config_reader& top) {
    communicator_defaults d;
    const json* list = top.raw("communicators");
    if (list == nullptr) {
        return d;
    }
    top.check(list->is_array(), "communicators", "expected an array, found " + describe(*list));
    for (std::size_t i = 0; i < list->size(); ++i) {
        config_reader entry((*list)[i], index_path("communicators", i));
        const auto cls = entry.required<std::string>("class_name");
        config_reader params = entry.object("params");
        communicator_spec spec{cls, config_of(params), entry.path_of("params") + ".config"};
        entry.finish();
        if (d.first.empty()) {
            d.first = cls;
        }
        d.by_class.emplace(cls, std::move(spec));
    }
    return d;
}

/// The communicator of one component entry: its own `params.communicator` (over the default of its class),
/// else the first top-level one, else a MemoryCommunicator.
communicator_spec read_entry_communicator(config_reader& params, const communicator_defaults& defaults) {
    if (auto ref = read_class_ref(params, "communicator")) {
        const auto d = defaults.by_class.find(ref->class_name);
        communicator_spec comm = d != defaults.by_class.end()
                                     ? d->second
                                     : communicator_spec{ref->class_name, json::object(), ref->config_path};
        if (!ref->config.empty()) {
            comm.config.update(ref->config);
            comm.path = ref->config_path;
        }
        return comm;
    }
    if (!defaults.first.empty()) {
        return defaults.by_class.at(defaults.first);
    }
    return {"MemoryCommunicator", json::object(), "communicators"};
}

void load_plugins(config_reader& top, registry& reg, experiment& ex) {
    const json* plugins = top.raw("plugins");
    if (plugins == nullptr) {
        return;
    }
    const std::filesystem::path& base = ex.run.folder;  // the experiment file's folder unless run.folder says
    top.check(plugins->is_array(), "plugins", "expected an array of library paths, found " + describe(*plugins));
    for (std::size_t i = 0; i < plugins->size(); ++i) {
        const json& p = (*plugins)[i];
        const std::string path = index_path("plugins", i);
        if (!p.is_string()) {
            throw config_error(path, "expected a library path, found " + describe(p));
        }
        auto file = std::filesystem::path(p.get<std::string>());
        if (file.is_relative()) {
            file = base / file;
        }
        try {
            reg.load_plugin(file);
        } catch (const config_error&) {
            throw;
        } catch (const std::exception& e) {
            throw config_error(path, e.what());
        }
        ex.plugins.push_back(file);
        ex.document["plugins"][i] = file.string();
    }
}

/// One distinct communicator per configuration: the index of `comm` in `ex.communicators`, added if new.
std::size_t communicator_index(communicator_spec comm, const registry& reg, experiment& ex) {
    auto same = std::find_if(ex.communicators.begin(), ex.communicators.end(),
                             [&](const auto& c) { return c.class_name == comm.class_name && c.config == comm.config; });
    if (same == ex.communicators.end()) {
        const auto built = build_communicator(comm, reg, {});
        comm.crosses_processes = built->crosses_processes();
        comm.has_barrier = built->make_barrier("check", 1) != nullptr;
        comm.has_rendezvous = built->make_rendezvous(rendezvous_scope::run) != nullptr;
        ex.communicators.push_back(std::move(comm));
        same = std::prev(ex.communicators.end());
    }
    return static_cast<std::size_t>(same - ex.communicators.begin());
}

/// The spec of one entry of a component section, before it is copied `count` times.
struct entry_spec {
    component_spec spec;
    unsigned count = 1;
    unsigned processes = 0;          ///< shards of a Process entry; 0: a process per copy
    std::vector<std::string> hosts;  ///< where its processes run, in turn; empty: this machine
};

entry_spec read_entry(const json& node, kind what, const std::string& path, const communicator_defaults& defaults,
                      const registry& reg, experiment& ex) {
    entry_spec e;
    component_spec& spec = e.spec;
    spec.what = what;
    spec.path = path;
    spec.folder = ex.run.folder;
    config_reader entry(node, spec.path);
    spec.class_name = entry.required<std::string>("class_name");
    const auto worker = entry.optional<std::string>("worker", "Thread");
    entry.check(worker == "Thread" || worker == "Process", "worker",
                fmt::format("expected \"Thread\" or \"Process\", found \"{}\"", worker));
    spec.worker = worker == "Process" ? worker_kind::process : worker_kind::thread;
    const auto restart = entry.optional<std::string>("restart", "never");
    entry.check(restart == "never" || restart == "on-failure", "restart",
                fmt::format("expected \"never\" or \"on-failure\", found \"{}\"", restart));
    spec.restart_on_failure = restart == "on-failure";
    spec.max_restarts = entry.optional<unsigned>("max_restarts", 3);

    config_reader params = entry.object("params");
    spec.config = config_of(params);
    if (auto ctrl = read_class_ref(params, "controller")) {
        if (what != kind::agent) {
            throw config_error(params.path_of("controller"), "only agents take a controller");
        }
        spec.controller_class = ctrl->class_name;
        spec.controller_config = ctrl->config;
    }
    spec.communicator = communicator_index(read_entry_communicator(params, defaults), reg, ex);
    e.count = entry.optional<unsigned>("count", 1);
    entry.check(e.count >= 1 && e.count <= max_components, "count",
                fmt::format("must be from 1 to {} (the largest swarm maf is measured with is 100,000), found {}",
                            max_components, e.count));
    if (entry.raw("processes") != nullptr) {
        e.processes = entry.optional<unsigned>("processes", 1);
        entry.check(spec.worker == worker_kind::process, "processes",
                    "spreads a Process entry over shards: set \"worker\": \"Process\" too");
        entry.check(e.processes >= 1 && e.processes <= e.count, "processes",
                    fmt::format("must be from 1 to the entry's count ({}), found {}", e.count, e.processes));
    }
    if (const json* hosts = entry.raw("hosts")) {
        entry.check(spec.worker == worker_kind::process, "hosts",
                    "places worker processes on hosts: set \"worker\": \"Process\" too");
        if (hosts->is_string()) {
            e.hosts.push_back(hosts->get<std::string>());
        } else if (hosts->is_array()) {
            for (const auto& h : *hosts) {
                entry.check(h.is_string(), "hosts", "expected host names (strings)");
                e.hosts.push_back(h.get<std::string>());
            }
        }
        const bool any = e.hosts == std::vector<std::string>{"*"};
        entry.check(any || (!e.hosts.empty() && std::none_of(e.hosts.begin(), e.hosts.end(),
                                                             [](const auto& h) { return !is_plain_name(h); })),
                    "hosts",
                    fmt::format("expected a host's name (`maf host --name`), a list of them, or \"*\" for every host "
                                "that joined; a name is {}",
                                plain_name_rule));
    }
    entry.finish();
    const json& id = spec.config.value("agent_id", json());
    if (id.is_string() && e.count > 1 && id.get<std::string>().find("{i}") == std::string::npos) {
        throw config_error(spec.path + ".params.config.agent_id",
                           fmt::format("with \"count\": {}, the id needs \"{{i}}\" (e.g. \"drone-{{i}}\")", e.count));
    }
    return e;
}

/// Agent ids name records (rows of positions.csv, fields/<id>.npy) and communicator keys: 1 to 100 ASCII
/// letters, digits and `_ - . : /` (a Crazyflie's id is its URI), not starting with '.', unique, and no two
/// whose record files would have the same name (`a/b` and `a_b`). `stems` maps file names to the ids so far.
void check_agent_id(const std::string& path, const std::string& id, std::map<std::string, std::string>& stems) {
    constexpr std::size_t longest = 100;
    const auto bad =
        std::find_if(id.begin(), id.end(), [](char c) { return !is_file_name_char(c) && c != ':' && c != '/'; });
    if (id.empty() || id.size() > longest || bad != id.end() || id.front() == '.') {
        const std::string shown = json(id.substr(0, 40)).dump() + (id.size() > 40 ? "..." : "");
        throw config_error(path, fmt::format("agent id {} is not a valid id: use 1 to {} letters, digits and "
                                             "_ - . : / (not starting with '.')",
                                             shown, longest));
    }
    const auto [at, fresh] = stems.emplace(file_stem(id), id);
    if (!fresh) {
        throw config_error(path, at->second == id
                                     ? fmt::format("agent id \"{}\" is used by another agent", id)
                                     : fmt::format("agent ids \"{}\" and \"{}\" would share the record files "
                                                   "fields/{}.*: rename one",
                                                   at->second, id, at->first));
    }
}

// The memory estimate's constants, measured on the bench's swarms (docs/configuration.md, "Memory").
constexpr std::uint64_t per_component_bytes = 8 << 10;  // a component's context, task and small state
constexpr std::uint64_t process_bytes = 64 << 20;       // maf and its libraries
constexpr std::uint64_t config_bytes_per_byte = 25;     // a parsed config and its components' copies of it

/// Per class: how many components, and the bytes they need together.
using class_memory = std::map<std::string, std::pair<std::size_t, std::uint64_t>>;

/// The `count` components of one entry, with `component_checks::build_each` each built once (and discarded) to
/// check its config.
void add_copies(entry_spec e, const registry& reg, shared_values& shared, std::map<std::string, std::string>& agent_ids,
                experiment& ex, class_memory& memory, component_checks checks) {
    const json pattern = e.spec.config.value("agent_id", json());
    const std::string entry = e.spec.path;
    for (std::size_t k = 0; k < e.count; ++k) {
        // The last copy takes the entry's config: a config of millions of points is not held twice.
        component_spec clone = k + 1 == e.count ? std::move(e.spec) : e.spec;
        clone.copy = {k, e.count, entry};
        if (e.count > 1) {
            clone.path = fmt::format("{}#{}", entry, k);
        }
        if (pattern.is_string()) {
            clone.config["agent_id"] = copy_id(pattern.get<std::string>(), k);
        }
        clone.id = pattern.is_string() ? clone.config["agent_id"].get<std::string>() : clone.path;
        if (clone.worker == worker_kind::process) {
            // Shards take consecutive copies, as evenly as they divide, and the hosts take the processes in turn.
            const std::size_t process = e.processes == 0 ? k : k * e.processes / e.count;
            clone.process =
                e.processes == 0 ? clone.path : fmt::format("{} shard {} of {}", entry, process + 1, e.processes);
            if (!e.hosts.empty()) {
                clone.host = e.hosts[process % e.hosts.size()];
            }
        }
        if (clone.what == kind::agent && pattern.is_string()) {  // else the class reports the missing id
            check_agent_id(clone.path + ".params.config.agent_id", clone.id, agent_ids);
        }
        std::size_t published = 0;
        if (checks == component_checks::build_each) {
            const auto built = build_component(clone, reg, shared, ex.run.seed);  // checks `delay` among the rest
            auto& [count, bytes] = memory[clone.class_name];
            ++count;
            bytes += per_component_bytes + built->memory_bytes();
            published = clone.worker == worker_kind::process ? built->published_bytes() : 0;
        }
        const auto& r = find_class(reg, clone.what, clone.class_name, entry + ".class_name");
        const double delay_ms = clone.config.value("delay", r.default_delay_ms);
        clone.dimensions = r.dimensions;
        clone.period = std::chrono::nanoseconds(static_cast<std::int64_t>(delay_ms * 1e6));
        if (published > 0) {
            ex.process_traffic.bytes_per_s += static_cast<double>(published) * 1000 / delay_ms;
            ex.process_traffic.publishers = clone.class_name;
        }
        ex.components.push_back(std::move(clone));
    }
}

/// The run's memory: the processes, the config each holds, and the components (docs/configuration.md).
memory_estimate estimate_memory(const experiment& ex, const class_memory& memory) {
    std::error_code ignored;
    const auto file = std::filesystem::file_size(ex.source, ignored);
    const std::uint64_t config = file == static_cast<std::uintmax_t>(-1) ? 0 : file * config_bytes_per_byte;
    const auto processes = static_cast<std::uint64_t>(1 + ex.processes.size());
    memory_estimate out{processes * (process_bytes + config), ""};
    std::uint64_t largest = 0;
    for (const auto& [name, figures] : memory) {
        const auto& [count, bytes] = figures;
        out.bytes += bytes;
        if (bytes > largest) {
            largest = bytes;
            out.largest = fmt::format("{} {} at {} each", count, name, format_bytes(bytes / count));
        }
    }
    if (processes * config > largest) {
        out.largest = fmt::format("the config, {} in each of {} processes", format_bytes(config), processes);
    }
    return out;
}

/// The checks that span components: workers against the clock and the communicators.
void check_workers(const experiment& ex) {
    const component_spec* first_process = nullptr;
    for (const auto& spec : ex.components) {
        const auto& comm = ex.communicators[spec.communicator];
        if (spec.worker == worker_kind::process && ex.run.clock == clock_kind::virtual_time) {
            // One barrier holds every process in lock step, so they must all meet on one communicator.
            if (first_process == nullptr) {
                first_process = &spec;
            } else if (spec.communicator != first_process->communicator) {
                throw config_error(spec.path + ".params.communicator",
                                   fmt::format("under the virtual clock every Process worker must use one "
                                               "communicator (the tick barrier is on it), and {} uses another",
                                               first_process->path));
            }
            if (!comm.has_barrier) {
                throw config_error(spec.path + ".worker",
                                   fmt::format("under the virtual clock, Process workers step in lock step through "
                                               "their communicator's tick barrier, and {} has none: use a "
                                               "RedisCommunicator, \"worker\": \"Thread\", or the realtime clock",
                                               comm.class_name));
            }
            if (spec.restart_on_failure) {
                throw config_error(spec.path + ".restart",
                                   "a restarted process cannot rejoin a virtual-clock run where it left off: use "
                                   "\"restart\": \"never\" (or the realtime clock)");
            }
        }
        if (!spec.host.empty() && !comm.has_rendezvous) {
            throw config_error(spec.path + ".hosts",
                               fmt::format("hosts meet through a communicator with a rendezvous (RedisCommunicator "
                                           "has one), and this entry uses {}, which has none",
                                           comm.class_name));
        }
        if (spec.worker == worker_kind::process && !comm.crosses_processes) {
            throw config_error(spec.path + ".worker",
                               fmt::format("a Process worker needs a communicator that crosses processes, and {} "
                                           "does not: use \"worker\": \"Thread\", or a RedisCommunicator",
                                           comm.class_name));
        }
    }
}

/// The worker processes of `components`, in order of their first component.
std::vector<process_spec> processes_of(const std::vector<component_spec>& components) {
    std::vector<process_spec> out;
    std::map<std::string, std::size_t, std::less<>> index;
    for (const auto& c : components) {
        if (c.process.empty()) {
            continue;
        }
        const auto [at, fresh] = index.try_emplace(c.process, out.size());
        if (fresh) {
            out.push_back({c.process, {}, c.restart_on_failure, c.max_restarts, c.host});
        }
        out[at->second].components.push_back(&c);
    }
    return out;
}

}  // namespace

std::string process_spec::describe() const {
    if (components.size() == 1 && components.front()->path == name) {
        return components.front()->name();
    }
    return fmt::format("{} ({} components: {} to {})", name, components.size(), components.front()->name(),
                       components.back()->name());
}

std::string component_spec::name() const {
    if (what == kind::agent) {
        return fmt::format("{} ({} \"{}\")", path, class_name, id);
    }
    return fmt::format("{} ({})", path, class_name);
}

std::chrono::nanoseconds agents_period(const experiment& ex, std::string_view controller_class, std::string_view who) {
    std::optional<std::chrono::nanoseconds> period;
    for (const auto& c : ex.components) {
        if (c.what != kind::agent || c.controller_class != controller_class) {
            continue;
        }
        if (period && c.period != *period) {
            throw config_error(c.path + ".params.config.delay",
                               fmt::format("{} must have the same delay, so that a step is one step of all", who));
        }
        period = c.period;
    }
    if (!period) {
        throw config_error("agents", fmt::format("no agent with a controller to replace by {}", controller_class));
    }
    return *period;
}

int agents_dimensions(const experiment& ex, std::string_view controller_class, std::string_view who) {
    const component_spec* first = nullptr;
    for (const auto& c : ex.components) {
        if (c.what != kind::agent || c.controller_class != controller_class) {
            continue;
        }
        if (first == nullptr) {
            first = &c;
        } else if (std::max(c.dimensions, 2) != std::max(first->dimensions, 2)) {
            throw config_error(c.path, fmt::format("{} must move in the same dimensions: {} moves in {}D and {} in {}D",
                                                   who, first->name(), std::max(first->dimensions, 2), c.name(),
                                                   std::max(c.dimensions, 2)));
        }
    }
    if (first == nullptr) {
        throw config_error("agents", fmt::format("no agent with a controller to replace by {}", controller_class));
    }
    return std::max(first->dimensions, 2);
}

std::unique_ptr<communicator> build_communicator(const communicator_spec& spec, const registry& reg,
                                                 const communicator_options& options) {
    const auto& r = find_class(reg, kind::communicator, spec.class_name, spec.path + ".class_name");
    config_reader config(spec.config, spec.path);
    config.declare(r.keys, r.name);
    auto c = std::get<communicator_factory>(r.factory)(config, options);
    config.finish();
    return c;
}

std::unique_ptr<component> build_component(const component_spec& spec, const registry& reg, shared_values& shared,
                                           std::uint64_t run_seed) {
    // Errors name the entry's path in the file, also for its copies ("agents[0]", not "agents[0]#3").
    const std::string& at = spec.copy.entry.empty() ? spec.path : spec.copy.entry;
    const auto& r = find_class(reg, spec.what, spec.class_name, at + ".class_name");
    std::unique_ptr<controller> ctrl;
    const std::string controller_path = at + ".params.controller";
    if (!spec.controller_class.empty()) {
        const auto& cr = find_class(reg, kind::controller, spec.controller_class, controller_path + ".class_name");
        config_reader cc(spec.controller_config, controller_path + ".params.config", spec.folder);
        cc.declare(cr.keys, cr.name);
        ctrl = std::get<controller_factory>(cr.factory)(cc, shared);
        cc.finish();
    }
    config_reader config(spec.config, at + ".params.config", spec.folder);
    config.declare(r.keys, r.name);
    // Read by the runtime, known to every component: from 10 us (finer is not a period the clock can keep) to a day.
    const double delay_ms = config.positive("delay", r.default_delay_ms);
    config.check(delay_ms >= min_delay_ms && delay_ms <= max_delay_ms, "delay",
                 fmt::format("must be from {} to {} ms (a day), found {}", min_delay_ms, max_delay_ms, delay_ms));
    component_args args(config, std::move(ctrl), controller_path, spec.controller_class, shared, spec.copy, run_seed);
    auto c = std::get<component_factory>(r.factory)(args);
    config.finish();
    if (args.has_untaken_controller()) {
        throw config_error(controller_path, fmt::format("{} takes no controller", spec.class_name));
    }
    return c;
}

experiment load_experiment(json document, const std::filesystem::path& source, const run_overrides& overrides,
                           registry& reg, component_checks checks) {
    experiment ex;
    ex.source = source;
    ex.document = apply_overrides(std::move(document), overrides);
    config_reader top(ex.document, "");
    ex.run = read_run(top, source);
    ex.document["run"]["name"] = ex.run.name;  // children read the resolved config from another file name
    ex.document["run"]["folder"] = ex.run.folder.string();
    load_plugins(top, reg, ex);
    const communicator_defaults defaults = read_communicators(top);

    std::map<std::string, std::string> agent_ids;  // by the file name of their records
    shared_values shared;
    class_memory memory;
    for (const auto& [section, what] : component_sections) {
        const json* list = top.raw(section);
        if (list == nullptr) {
            continue;
        }
        top.check(list->is_array(), section, "expected an array of components, found " + describe(*list));
        for (std::size_t i = 0; i < list->size(); ++i) {
            entry_spec e = read_entry((*list)[i], what, index_path(section, i), defaults, reg, ex);
            if (ex.components.size() + e.count > max_components) {
                throw config_error(index_path(section, i) + ".count",
                                   fmt::format("the experiment would have more than {} components", max_components));
            }
            add_copies(std::move(e), reg, shared, agent_ids, ex, memory, checks);
        }
    }
    top.finish();
    check_workers(ex);
    ex.processes = processes_of(ex.components);
    if (ex.components.empty()) {
        throw config_error("", "the experiment has no components: add agents, environments or log_handlers");
    }
    ex.memory = estimate_memory(ex, memory);
    const bool on_hosts =
        std::any_of(ex.processes.begin(), ex.processes.end(), [](const auto& p) { return !p.host.empty(); });
    if (on_hosts && checks == component_checks::build_each) {
        // The root signs its hosts' jobs: say now, not at the start, that it has no key.
        static_cast<void>(load_job_key(ex.run));
    }
    return ex;
}

bool is_plain_name(std::string_view name, std::size_t longest) noexcept {
    const auto allowed = [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' || c == '-';
    };
    return !name.empty() && name.size() <= longest && name[0] != '.' && name[0] != '-' &&
           std::all_of(name.begin(), name.end(), allowed);
}

std::string format_bytes(std::uint64_t bytes) {
    const auto b = static_cast<double>(bytes);
    if (b >= 0x1p30) {
        return fmt::format("{:.1f} GiB", b / 0x1p30);
    }
    if (b >= 0x1p20) {
        return fmt::format("{:.0f} MiB", b / 0x1p20);
    }
    return b >= 0x1p10 ? fmt::format("{:.0f} KiB", b / 0x1p10) : fmt::format("{} bytes", bytes);
}

void check_memory(const experiment& ex) {
    std::ifstream in("/proc/meminfo");
    std::string key;
    std::uint64_t kib = 0;
    std::string unit;
    while (in >> key >> kib >> unit && key != "MemAvailable:") {
    }
    if (key != "MemAvailable:") {
        return;
    }
    const std::uint64_t available = kib * 1024;
    if (ex.memory.bytes > available) {
        throw config_error("", fmt::format("a run of this experiment needs about {} of memory, and this machine has {} "
                                           "available; the largest share: {}. Run fewer or smaller components, or "
                                           "spread them over machines",
                                           format_bytes(ex.memory.bytes), format_bytes(available), ex.memory.largest));
    }
}

}  // namespace maf
