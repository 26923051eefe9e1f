#include "runtime/experiment.hpp"

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include <fmt/format.h>

namespace maf {

namespace {

constexpr std::array<std::pair<std::string_view, kind>, 3> component_sections{
    {{"environments", kind::environment}, {"agents", kind::agent}, {"log_handlers", kind::log_handler}}};

struct field_position {
    double x;
    double y;
    double z;
};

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

run_settings read_run(config_reader& top, const std::filesystem::path& source) {
    config_reader r = top.object("run");
    run_settings s;
    const auto clock = r.optional<std::string>("clock", "realtime");
    r.check(clock == "realtime" || clock == "virtual", "clock",
            fmt::format("expected \"realtime\" or \"virtual\", found \"{}\"", clock));
    s.clock = clock == "virtual" ? clock_kind::virtual_time : clock_kind::realtime;
    if (auto d = r.maybe<double>("duration")) {
        r.check(*d > 0, "duration", fmt::format("must be greater than 0 seconds, found {}", *d));
        s.duration_s = d;
    }
    s.seed = r.optional<std::uint64_t>("seed", 0);
    s.name = r.optional<std::string>("name", source.stem().string());
    r.check(!s.name.empty() && s.name.find('/') == std::string::npos, "name", "must be a non-empty name without '/'");
    s.out = r.optional<std::string>("out", "");
    s.runs_root = r.optional<std::string>("runs_root", "runs");
    s.threads = r.optional<unsigned>("threads", 0);
    s.grace_s = r.positive("grace_s", 5.0);
    if (s.clock == clock_kind::virtual_time && !s.duration_s) {
        throw config_error("run.duration",
                           "the virtual clock needs a duration in simulated seconds (set run.duration or --duration)");
    }
    return s;
}

void apply_overrides(json& doc, const run_overrides& o) {
    if (!doc.is_object()) {
        return;
    }
    json& run = doc["run"];
    if (run.is_null()) {
        run = json::object();
    }
    if (!run.is_object()) {
        return;  // reported by read_run with its path
    }
    if (o.clock) {
        run["clock"] = *o.clock;
    }
    if (o.duration_s) {
        run["duration"] = *o.duration_s;
    }
    if (o.seed) {
        run["seed"] = *o.seed;
    }
    if (o.out) {
        run["out"] = o.out->string();
    }
    if (o.threads) {
        run["threads"] = *o.threads;
    }
}

std::pair<std::size_t, std::size_t> line_and_column(const std::string& text, std::size_t byte) {
    std::size_t line = 1;
    std::size_t column = 1;
    for (std::size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
        if (text[i] == '\n') {
            ++line;
            column = 1;
        } else {
            ++column;
        }
    }
    return {line, column};
}

bool has_position_rule(const json& config) {
    const json& p = config.is_object() ? config.value("initial_position", json()) : json();
    return p.is_object() && (p.contains("grid") || p.contains("uniform"));
}

/// The configs of `count` copies of one entry: `agent_id` with `{i}` replaced by 0 .. count-1, and an
/// `initial_position` rule (`{"grid": {x_min, x_max, y_min, y_max}}`, or `{"uniform": {..., "seed"}}`)
/// turned into each copy's position.
std::vector<json> expand(const json& config, unsigned count, const std::string& path, std::uint64_t run_seed) {
    const std::string config_path = path + ".params.config";
    std::string pattern;
    if (config.contains("agent_id") && config["agent_id"].is_string()) {
        pattern = config["agent_id"].get<std::string>();
        if (count > 1 && pattern.find("{i}") == std::string::npos) {
            throw config_error(config_path + ".agent_id",
                               fmt::format("with \"count\": {}, the id needs \"{{i}}\" (e.g. \"drone-{{i}}\")", count));
        }
    }
    std::function<field_position(unsigned)> position;
    if (has_position_rule(config)) {
        config_reader rule(config["initial_position"], config_path + ".initial_position");
        const bool grid = rule.raw("grid") != nullptr;
        config_reader area = rule.object(grid ? "grid" : "uniform");
        const double x_min = area.required<double>("x_min");
        const double x_max = area.required<double>("x_max");
        const double y_min = area.required<double>("y_min");
        const double y_max = area.required<double>("y_max");
        area.check(x_min < x_max && y_min < y_max, "x_max", "the area must have x_min < x_max and y_min < y_max");
        const double z = rule.optional<double>("z", 0);
        const auto seed = grid ? 0 : area.optional<std::uint64_t>("seed", run_seed);
        rule.finish();
        if (grid) {
            const double w = x_max - x_min;
            const double h = y_max - y_min;
            const auto cols = static_cast<unsigned>(std::ceil(std::sqrt(count * w / h)));
            const unsigned rows = (count + cols - 1) / cols;
            position = [=](unsigned k) {
                return field_position{x_min + (k % cols + 0.5) * w / cols, y_min + (k / cols + 0.5) * h / rows, z};
            };
        } else {
            auto rng = std::make_shared<std::mt19937_64>(seed);
            position = [=](unsigned) {
                std::uniform_real_distribution<double> x(x_min, x_max);
                std::uniform_real_distribution<double> y(y_min, y_max);
                const double px = x(*rng);
                return field_position{px, y(*rng), z};
            };
        }
    }
    std::vector<json> out;
    out.reserve(count);
    for (unsigned k = 0; k < count; ++k) {
        json c = config;
        if (!pattern.empty()) {
            std::string id = pattern;
            for (auto at = id.find("{i}"); at != std::string::npos; at = id.find("{i}", at)) {
                id.replace(at, 3, std::to_string(k));
            }
            c["agent_id"] = id;
        }
        if (position) {
            const auto p = position(k);
            c["initial_position"] = {{"x", p.x}, {"y", p.y}, {"z", p.z}};
        }
        out.push_back(std::move(c));
    }
    return out;
}

}  // namespace

std::string component_spec::name() const {
    if (what == kind::agent) {
        return fmt::format("{} ({} \"{}\")", path, class_name, id);
    }
    return fmt::format("{} ({})", path, class_name);
}

json read_json_file(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        throw config_error("", fmt::format("cannot read {}: {}", file.string(), std::strerror(errno)));
    }
    std::stringstream buffer;
    buffer << in.rdbuf();
    const std::string text = buffer.str();
    try {
        return json::parse(text);
    } catch (const json::parse_error& e) {
        const auto [line, column] = line_and_column(text, e.byte);
        std::string what = e.what();
        if (const auto colon = what.find(": "); colon != std::string::npos) {
            what = what.substr(colon + 2);  // drop nlohmann's "[json.exception...] parse error at ..." prefix
        }
        throw config_error(
            "", fmt::format("{}: invalid JSON at line {}, column {}: {}", file.string(), line, column, what));
    }
}

std::unique_ptr<communicator> build_communicator(const communicator_spec& spec, const registry& reg,
                                                 const communicator_options& options) {
    const auto& r = find_class(reg, kind::communicator, spec.class_name, spec.path + ".class_name");
    config_reader config(spec.config, spec.path);
    auto c = std::get<communicator_factory>(r.factory)(config, options);
    config.finish();
    return c;
}

std::unique_ptr<component> build_component(const component_spec& spec, const registry& reg, shared_values& shared) {
    const auto& r = find_class(reg, spec.what, spec.class_name, spec.path + ".class_name");
    std::unique_ptr<controller> ctrl;
    const std::string controller_path = spec.path + ".params.controller";
    if (!spec.controller_class.empty()) {
        const auto& cr = find_class(reg, kind::controller, spec.controller_class, controller_path + ".class_name");
        config_reader cc(spec.controller_config, controller_path + ".params.config");
        ctrl = std::get<controller_factory>(cr.factory)(cc);
        cc.finish();
    }
    config_reader config(spec.config, spec.path + ".params.config");
    static_cast<void>(config.positive("delay", r.default_delay_ms));  // read by the runtime; known to every component
    component_args args(config, std::move(ctrl), controller_path, spec.controller_class, shared);
    auto c = std::get<component_factory>(r.factory)(args);
    config.finish();
    if (args.has_untaken_controller()) {
        throw config_error(controller_path, fmt::format("{} takes no controller", spec.class_name));
    }
    return c;
}

experiment load_experiment(json document, const std::filesystem::path& source, const run_overrides& overrides,
                           registry& reg) {
    experiment ex;
    ex.source = source;
    apply_overrides(document, overrides);
    ex.document = std::move(document);
    config_reader top(ex.document, "");
    ex.run = read_run(top, source);
    ex.document["run"]["name"] = ex.run.name;  // children read the resolved config from another file name

    const auto base =
        source.has_parent_path() ? std::filesystem::absolute(source).parent_path() : std::filesystem::current_path();
    if (const json* plugins = top.raw("plugins")) {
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

    // Top-level communicators give the defaults; a component's own entry of the same class overrides keys.
    std::map<std::string, communicator_spec> defaults;
    std::string first_default;
    if (const json* list = top.raw("communicators")) {
        top.check(list->is_array(), "communicators", "expected an array, found " + describe(*list));
        for (std::size_t i = 0; i < list->size(); ++i) {
            config_reader entry((*list)[i], index_path("communicators", i));
            const auto cls = entry.required<std::string>("class_name");
            config_reader params = entry.object("params");
            communicator_spec spec{cls, config_of(params), entry.path_of("params") + ".config"};
            entry.finish();
            if (first_default.empty()) {
                first_default = cls;
            }
            defaults.emplace(cls, std::move(spec));
        }
    }

    std::set<std::string> agent_ids;
    shared_values shared;
    for (const auto& [section, what] : component_sections) {
        const json* list = top.raw(section);
        if (list == nullptr) {
            continue;
        }
        top.check(list->is_array(), section, "expected an array of components, found " + describe(*list));
        for (std::size_t i = 0; i < list->size(); ++i) {
            component_spec spec;
            spec.what = what;
            spec.path = index_path(section, i);
            config_reader entry((*list)[i], spec.path);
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
            communicator_spec comm;
            if (auto ref = read_class_ref(params, "communicator")) {
                const auto d = defaults.find(ref->class_name);
                comm = d != defaults.end() ? d->second
                                           : communicator_spec{ref->class_name, json::object(), ref->config_path};
                if (!ref->config.empty()) {
                    comm.config.update(ref->config);
                    comm.path = ref->config_path;
                }
            } else if (!first_default.empty()) {
                comm = defaults.at(first_default);
            } else {
                comm = {"MemoryCommunicator", json::object(), "communicators"};
            }
            const auto count = entry.optional<unsigned>("count", 1);
            entry.check(count >= 1, "count", "must be at least 1");
            entry.finish();

            // One instance per distinct communicator configuration.
            auto same = std::find_if(ex.communicators.begin(), ex.communicators.end(), [&](const auto& c) {
                return c.class_name == comm.class_name && c.config == comm.config;
            });
            if (same == ex.communicators.end()) {
                comm.crosses_processes = build_communicator(comm, reg, {})->crosses_processes();
                ex.communicators.push_back(comm);
                same = std::prev(ex.communicators.end());
            }
            spec.communicator = static_cast<std::size_t>(same - ex.communicators.begin());

            const auto clones = count == 1 && !has_position_rule(spec.config)
                                    ? std::vector<json>{spec.config}
                                    : expand(spec.config, count, spec.path, ex.run.seed);
            for (std::size_t k = 0; k < clones.size(); ++k) {
                component_spec clone = spec;
                clone.config = clones[k];
                if (count > 1) {
                    clone.path = fmt::format("{}#{}", spec.path, k);
                }
                const json& id = clone.config.is_object() ? clone.config.value("agent_id", json()) : json();
                clone.id = id.is_string() ? id.get<std::string>() : clone.path;
                if (what == kind::agent && !agent_ids.insert(clone.id).second) {
                    throw config_error(clone.path + ".params.config.agent_id",
                                       fmt::format("agent id \"{}\" is used by another agent", clone.id));
                }
                static_cast<void>(build_component(clone, reg, shared));  // checks `delay` among the rest
                const double delay_ms = clone.config.value("delay", reg.find(what, clone.class_name)->default_delay_ms);
                clone.period = std::chrono::nanoseconds(static_cast<std::int64_t>(delay_ms * 1e6));
                ex.components.push_back(std::move(clone));
            }
        }
    }
    top.finish();

    // Checks that span components.
    for (const auto& spec : ex.components) {
        if (spec.worker == worker_kind::process && ex.run.clock == clock_kind::virtual_time) {
            throw config_error(spec.path + ".worker",
                               "the virtual clock runs every component in one process: use \"worker\": \"Thread\" "
                               "(or the realtime clock)");
        }
        if (spec.worker == worker_kind::process && !ex.communicators[spec.communicator].crosses_processes) {
            throw config_error(
                spec.path + ".worker",
                fmt::format("a Process worker needs a communicator that crosses processes, and {} does not: use "
                            "\"worker\": \"Thread\", or a RedisCommunicator",
                            ex.communicators[spec.communicator].class_name));
        }
    }
    if (ex.components.empty()) {
        throw config_error("", "the experiment has no components: add agents, environments or log_handlers");
    }
    return ex;
}

}  // namespace maf
