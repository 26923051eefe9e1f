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

namespace {

void print_details(const registration& r) {
    fmt::print("{} ({}{}): {}\n", r.name, to_string(r.what), r.origin == "built-in" ? "" : ", " + r.origin,
               r.description);
    if (r.keys == nullptr) {
        fmt::print("  declares no config keys: its documentation says which it reads\n");
        return;
    }
    if (r.keys->empty()) {
        fmt::print("  no config keys\n");
    }
    for (const auto& k : *r.keys) {
        fmt::print("  {}  {}, {}\n      {}\n", k.name, k.type,
                   k.shown == "required" ? std::string("required") : "default " + k.shown, k.doc);
    }
}

}  // namespace

int print_class_details(const registry& reg, const std::optional<std::string>& name) {
    std::vector<std::string> names;
    bool first = true;
    for (const auto* r : reg.all()) {
        names.push_back(r->name);
        if (!name || r->name == *name) {
            fmt::print("{}", first ? "" : "\n");
            print_details(*r);
            first = false;
        }
    }
    if (first) {
        const std::string near = closest_match(*name, names);
        fmt::print(stderr, "maf plugins: no class is named \"{}\"{}; `maf plugins` lists them\n", *name,
                   near.empty() ? "" : fmt::format(" (did you mean \"{}\"?)", near));
        return 2;
    }
    return 0;
}

}  // namespace maf::cli
