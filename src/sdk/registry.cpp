#include "maf/registry.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "maf/plugin.hpp"

namespace maf {

std::string_view to_string(kind k) noexcept {
    switch (k) {
        case kind::agent:
            return "agent";
        case kind::controller:
            return "controller";
        case kind::environment:
            return "environment";
        case kind::log_handler:
            return "log handler";
        case kind::communicator:
            return "communicator";
    }
    return "?";
}

/// A loaded shared library, closed when the registry goes (after its factories are gone).
struct registry::library {
    explicit library(void* h) : handle(h) {}
    library(const library&) = delete;
    library& operator=(const library&) = delete;
    ~library() { dlclose(handle); }
    void* handle;
};

registry::registry() = default;

registry::~registry() {
    entries_.clear();  // factories may live in plugin code: drop them before the libraries
    libraries_.clear();
}

void registry::add(kind what, std::string name, std::string description,
                   std::variant<component_factory, controller_factory, communicator_factory> factory,
                   double default_delay_ms, std::shared_ptr<const config_keys> keys) {
    for (const auto& e : entries_) {
        if (e.name == name) {
            throw std::runtime_error(
                fmt::format("class name \"{}\" registered by {} is already registered by {}", name, origin_, e.origin));
        }
    }
    if (keys != nullptr && what != kind::controller && what != kind::communicator) {
        // Read by the runtime for every component, so declared for each.
        auto with_delay = std::make_shared<config_keys>();
        with_delay->push_back(
            key_of<double>("delay", default_delay_ms, "the period in ms, from 0.01 to 86,400,000 (a day)"));
        with_delay->insert(with_delay->end(), keys->begin(), keys->end());
        keys = std::move(with_delay);
    }
    entries_.push_back({what, std::move(name), std::move(description), origin_, std::move(factory), default_delay_ms,
                        std::move(keys)});
}

void registry::load_plugin(const std::filesystem::path& path) {
    if (!std::filesystem::exists(path)) {
        throw std::runtime_error(fmt::format("plugin library {} does not exist", path.string()));
    }
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
        throw std::runtime_error(fmt::format("cannot load plugin {}: {}", path.string(), dlerror()));
    }
    auto lib = std::make_unique<library>(handle);
    using abi_fn = int (*)();
    using register_fn = void (*)(registry*);
    auto* abi = reinterpret_cast<abi_fn>(dlsym(handle, "maf_plugin_abi"));
    auto* reg = reinterpret_cast<register_fn>(dlsym(handle, "maf_register_plugin"));
    if (abi == nullptr || reg == nullptr) {
        throw std::runtime_error(
            fmt::format("{} is not a maf plugin: it does not export maf_plugin_abi and maf_register_plugin "
                        "(define them with MAF_PLUGIN from <maf/plugin.hpp>)",
                        path.string()));
    }
    if (abi() != MAF_PLUGIN_ABI_VERSION) {
        throw std::runtime_error(fmt::format("plugin {} was built for plugin ABI {}, this maf has ABI {}: rebuild it",
                                             path.string(), abi(), MAF_PLUGIN_ABI_VERSION));
    }
    const std::size_t before = entries_.size();
    origin_ = path.string();
    try {
        reg(this);
    } catch (...) {
        // The plugin's partial registrations would point into a library we are about to close.
        entries_.resize(before);
        origin_ = "built-in";
        throw;
    }
    origin_ = "built-in";
    libraries_.push_back(std::move(lib));
}

const registration* registry::find(kind what, std::string_view name) const {
    for (const auto& e : entries_) {
        if (e.what == what && e.name == name) {
            return &e;
        }
    }
    return nullptr;
}

std::vector<std::string> registry::names(kind what) const {
    std::vector<std::string> out;
    for (const auto& e : entries_) {
        if (e.what == what) {
            out.push_back(e.name);
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<const registration*> registry::all() const {
    std::vector<const registration*> out;
    for (const auto& e : entries_) {
        out.push_back(&e);
    }
    std::sort(out.begin(), out.end(),
              [](const auto* a, const auto* b) { return std::tie(a->what, a->name) < std::tie(b->what, b->name); });
    return out;
}

}  // namespace maf
