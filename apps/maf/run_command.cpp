// What `maf run`, `maf validate` and `maf plugins` share: loading an experiment, and listing classes.

#include <algorithm>

#include <fmt/format.h>

#include "commands.hpp"
#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"

namespace maf::cli {

namespace {

/// Adds a WebViewer (at `viewer`'s address) to `config`'s log handlers, unless it has one.
void add_viewer(json& config, const viewer_request& viewer) {
    if (!config.is_object()) {
        return;  // reported by the loader
    }
    auto& handlers = config["log_handlers"];
    if (handlers.is_null()) {
        handlers = json::array();
    }
    const bool has_one = handlers.is_array() && std::any_of(handlers.begin(), handlers.end(), [](const auto& h) {
                             return h.is_object() && h.value("class_name", "") == "WebViewer";
                         });
    if (!has_one && handlers.is_array()) {
        handlers.push_back(
            {{"class_name", "WebViewer"}, {"params", {{"config", {{"host", viewer.host}, {"port", viewer.port}}}}}});
    }
}

}  // namespace

experiment load(const std::string& file, const run_overrides& overrides, registry& reg, const viewer_request& viewer) {
    json config = read_json_file(file);
    if (viewer.wanted) {
        add_viewer(config, viewer);
    }
    auto ex = load_experiment(std::move(config), file, overrides, reg);
    check_memory(ex);
    return ex;
}

int print_plugins(const registry& reg) {
    kind current{};
    bool first = true;
    for (const auto* r : reg.all()) {
        if (first || r->what != current) {
            fmt::print("{}{}s:\n", first ? "" : "\n", to_string(r->what));
            current = r->what;
            first = false;
        }
        fmt::print("  {:<24} {}{}\n", r->name, r->description,
                   r->origin == "built-in" ? "" : fmt::format(" [{}]", r->origin));
    }
    return 0;
}

}  // namespace maf::cli
