#include "maf/component.hpp"

#include <cstdio>
#include <mutex>

namespace maf {

context::context(communicator& comm, std::filesystem::path run_dir, std::shared_ptr<spdlog::logger> log,
                 component_identity who, run_services& services, stop_function stop)
    : comm_(&comm),
      run_dir_(std::move(run_dir)),
      log_(std::move(log)),
      who_(std::move(who)),
      services_(&services),
      stop_(std::move(stop)) {}

void emergency_stop::listen(listener l) {
    std::optional<std::string> why;
    {
        const std::lock_guard lock(mutex_);
        why = why_;
        if (!why) {
            listeners_.push_back(std::move(l));
            return;
        }
    }
    l(*why);
}

void emergency_stop::pull(const std::string& why) {
    std::vector<listener> listeners;
    listener end_run;
    {
        const std::lock_guard lock(mutex_);
        if (why_) {
            return;
        }
        why_ = why;
        listeners = listeners_;
        end_run = end_run_;
    }
    for (const auto& l : listeners) {
        l(why);
    }
    if (end_run) {
        end_run(why);
    }
}

bool emergency_stop::pulled() const {
    const std::lock_guard lock(mutex_);
    return why_.has_value();
}

void emergency_stop::on_pull(listener end_run) {
    const std::lock_guard lock(mutex_);
    end_run_ = std::move(end_run);
}

void context::note(std::string_view text) const {
    log_->warn("{}", text);
    const std::lock_guard lock(notes_mutex_);
    notes_.emplace_back(text);
}

std::vector<std::string> context::notes() const {
    const std::lock_guard lock(notes_mutex_);
    return notes_;
}

void context::print(std::string_view line) {
    // One fwrite per line keeps lines whole; stdout is flushed so a piped or killed run shows every line.
    std::string buffer(line);
    buffer.push_back('\n');
    std::fwrite(buffer.data(), 1, buffer.size(), stdout);
    std::fflush(stdout);
}

component_args::component_args(config_reader& cfg, std::unique_ptr<controller> ctrl, std::string controller_path,
                               std::string controller_class, shared_values& values, copy_info which, std::uint64_t seed)
    : config(cfg),
      shared(values),
      copy(std::move(which)),
      run_seed(seed),
      controller_(std::move(ctrl)),
      controller_path_(std::move(controller_path)),
      controller_class_(std::move(controller_class)) {}

}  // namespace maf
