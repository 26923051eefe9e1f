#include "maf/experiment_document.hpp"

#include <algorithm>
#include <array>

namespace maf {

namespace {

constexpr std::array<std::string_view, 3> component_sections{"agents", "environments", "log_handlers"};

}  // namespace

nlohmann::json* experiment_document::run() {
    if (!doc_.is_object()) {
        return nullptr;
    }
    json& r = doc_["run"];
    if (r.is_null()) {
        r = json::object();
    }
    return r.is_object() ? &r : nullptr;
}

nlohmann::json* experiment_document::section(std::string_view name) {
    if (!doc_.is_object()) {
        return nullptr;
    }
    const auto it = doc_.find(name);
    return it != doc_.end() && it->is_array() ? &*it : nullptr;
}

experiment_document& experiment_document::set_run(std::string_view key, json value) {
    if (json* r = run()) {
        (*r)[key] = std::move(value);
    }
    return *this;
}

experiment_document& experiment_document::set_clock(std::string_view clock) {
    return set_run("clock", clock);
}

experiment_document& experiment_document::set_duration(double seconds) {
    return set_run("duration", seconds);
}

experiment_document& experiment_document::set_seed(std::uint64_t seed) {
    return set_run("seed", seed);
}

experiment_document& experiment_document::set_threads(unsigned threads) {
    return set_run("threads", threads);
}

experiment_document& experiment_document::set_speed(double speed) {
    return set_run("speed", speed);
}

experiment_document& experiment_document::set_out(const std::filesystem::path& dir) {
    return set_run("out", dir.string());
}

experiment_document& experiment_document::clear_out() {
    if (json* r = run()) {
        r->erase("out");
    }
    return *this;
}

experiment_document& experiment_document::use_only_communicator(json entry) {
    if (!doc_.is_object()) {
        return *this;
    }
    doc_["communicators"] = json::array({std::move(entry)});
    for (const auto name : component_sections) {
        if (json* entries = section(name)) {
            for (auto& e : *entries) {
                if (e.is_object()) {
                    e.erase("communicator");
                    if (auto params = e.find("params"); params != e.end() && params->is_object()) {
                        params->erase("communicator");
                    }
                }
            }
        }
    }
    return *this;
}

experiment_document& experiment_document::run_as_threads() {
    for (const auto name : component_sections) {
        if (json* entries = section(name)) {
            for (auto& e : *entries) {
                if (e.is_object()) {
                    e["worker"] = "Thread";
                    e.erase("processes");
                    e.erase("hosts");
                }
            }
        }
    }
    return *this;
}

experiment_document& experiment_document::add_log_handler(json entry) {
    if (!doc_.is_object()) {
        return *this;
    }
    json& handlers = doc_["log_handlers"];
    if (handlers.is_null()) {
        handlers = json::array();
    }
    if (!handlers.is_array()) {
        return *this;
    }
    const auto class_name = entry.value("class_name", std::string());
    const bool has_one = std::any_of(handlers.begin(), handlers.end(), [&](const json& h) {
        return h.is_object() && h.value("class_name", std::string()) == class_name;
    });
    if (!has_one) {
        handlers.push_back(std::move(entry));
    }
    return *this;
}

experiment_document& experiment_document::drop_log_handlers() {
    if (doc_.is_object()) {
        doc_.erase("log_handlers");
    }
    return *this;
}

experiment_document& experiment_document::replace_controllers(const json& controller) {
    return each_agent([&](json& entry) {
        if (auto params = entry.find("params");
            params != entry.end() && params->is_object() && params->contains("controller")) {
            (*params)["controller"] = controller;
        }
    });
}

experiment_document& experiment_document::scale_agents(std::size_t entry, unsigned count, bool in_processes,
                                                       unsigned processes) {
    json* agents = section("agents");
    if (agents == nullptr || entry >= agents->size() || !(*agents)[entry].is_object()) {
        return *this;
    }
    json& e = (*agents)[entry];
    e["count"] = count;
    if (in_processes) {
        e["worker"] = "Process";
        if (processes > 0) {
            e["processes"] = processes;
        } else {
            e.erase("processes");
        }
    }
    return *this;
}

}  // namespace maf
