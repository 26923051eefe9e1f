#include "common.hpp"

#include "maf/errors.hpp"

#include <algorithm>
#include <csignal>
#include <cstring>

#include <fmt/format.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

namespace maf {

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30U)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27U)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31U);
}

}  // namespace

std::shared_ptr<spdlog::logger> make_logger(const std::string& name, const std::filesystem::path& file,
                                            const std::string& level) {
    auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
    console->set_level(spdlog::level::from_str(level));
    auto log = std::make_shared<spdlog::logger>(name, console);
    log->set_level(spdlog::level::debug);
    log->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
    log->flush_on(spdlog::level::info);
    if (!file.empty()) {
        add_log_file(*log, file);
    }
    return log;
}

void add_log_file(spdlog::logger& log, const std::filesystem::path& file) {
    auto disk = std::make_shared<spdlog::sinks::basic_file_sink_mt>(file.string(), false);
    disk->set_level(spdlog::level::debug);
    disk->set_pattern("[%H:%M:%S.%e] [%n] [%l] %v");
    log.sinks().push_back(std::move(disk));
}

component_identity identity_of(const experiment& ex, const component_spec& spec) {
    const auto index = static_cast<std::uint64_t>(&spec - ex.components.data());
    return {spec.id, spec.name(), ex.run.name, spec.period, splitmix64(ex.run.seed ^ splitmix64(index))};
}

std::vector<std::unique_ptr<communicator>> open_communicators(const experiment& ex, const registry& reg,
                                                              const communicator_options& options,
                                                              const std::function<bool(std::size_t)>& wanted) {
    std::vector<std::unique_ptr<communicator>> out(ex.communicators.size());
    for (std::size_t i = 0; i < out.size(); ++i) {
        if (!wanted || wanted(i)) {
            out[i] = build_communicator(ex.communicators[i], reg, options);
            out[i]->open();
        }
    }
    return out;
}

std::vector<communicator*> pointers_of(const std::vector<std::unique_ptr<communicator>>& owned) {
    std::vector<communicator*> out;
    out.reserve(owned.size());
    for (const auto& c : owned) {
        out.push_back(c.get());
    }
    return out;
}

std::filesystem::path path_under(const std::filesystem::path& base, const std::filesystem::path& relative) {
    const auto root = std::filesystem::weakly_canonical(base);
    auto full = std::filesystem::weakly_canonical(root / relative);
    const auto [r, f] = std::mismatch(root.begin(), root.end(), full.begin(), full.end());
    if (relative.is_absolute() || r != root.end() || f == full.end()) {
        throw std::runtime_error(
            fmt::format("{} is not inside {}: refused", (root / relative).string(), root.string()));
    }
    return full;
}

unsigned pool_size(const run_settings& run) {
    return run.threads == 0 ? std::max(1U, std::thread::hardware_concurrency()) : run.threads;
}

bool stopped_by_signal(run_control& control, const run_options& options) {
    const int sig = options.signal != nullptr ? options.signal->load() : 0;
    if (sig == SIGQUIT) {
        control.emergency("SIGQUIT");  // Ctrl-\ in a terminal: every motor off at once
    } else if (sig != 0) {
        control.request_stop(fmt::format("stop requested by {}", signal_text(sig)));
    }
    return sig != 0;
}

void poll_stop_requests(run_control& control, const std::vector<communicator*>& shared) {
    for (communicator* c : shared) {
        try {
            if (c->stop_requested()) {
                control.request_stop("stop requested through the communicator");
            }
        } catch (const communicator_error& e) {
            control.fail(fmt::format("communicator {}", c->describe()), e.what());
        }
    }
}

}  // namespace maf
