// What `maf run`, `maf validate` and `maf plugins` share: loading an experiment, and listing classes.

#include <algorithm>

#include <fmt/format.h>

#include "commands.hpp"
#include "runtime/experiment.hpp"
#include "runtime/runtime.hpp"

namespace maf::cli {

experiment load(const std::string& file, run_overrides overrides, registry& reg, const viewer_request& viewer) {
    if (viewer.wanted) {  // unless the experiment has a WebViewer
        overrides.log_handlers.push_back(
            {{"class_name", "WebViewer"}, {"params", {{"config", {{"host", viewer.host}, {"port", viewer.port}}}}}});
    }
    auto ex = load_experiment(read_json_file(file), file, overrides, reg);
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
