#include "runtime/lockstep.hpp"

#include <limits>
#include <thread>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_sinks.h>

#include "common.hpp"
#include "local.hpp"

namespace maf {

namespace {

std::shared_ptr<spdlog::logger> stderr_logger() {
    auto log = std::make_shared<spdlog::logger>("maf", std::make_shared<spdlog::sinks::stderr_sink_mt>());
    log->set_level(spdlog::level::warn);
    return log;
}

}  // namespace

lockstep_run::lockstep_run(const experiment& ex, const registry& reg, const lockstep_options& options)
    : log_(options.log ? options.log : stderr_logger()), paced_(options.paced) {
    for (const auto& spec : ex.components) {
        if (spec.worker == worker_kind::process) {
            throw config_error(spec.path + ".worker", "a lock-step run hosts Thread components only, found Process");
        }
    }
    std::filesystem::create_directories(options.run_dir);
    comms_ = open_communicators(ex, reg, {fmt::format("{}-lockstep", ex.run.name), log_});
    local_components::settings s;
    s.ex = &ex;
    s.reg = &reg;
    for (const auto& spec : ex.components) {
        s.specs.push_back(&spec);
    }
    s.comms = pointers_of(comms_);
    s.virtual_clock = true;
    s.dir = options.run_dir;
    s.log = log_;
    s.control = &control_;
    s.request_stop = [this](std::string_view reason) { control_.request_stop(std::string(reason)); };
    s.shared = options.shared;
    s.prepare = options.prepare;
    locals_ = std::make_unique<local_components>(s);
    locals_->init();
    if (control_.failed()) {
        shut_down();
        throw std::runtime_error(control_.reason());
    }
    const auto duration =
        ex.run.duration_s
            ? std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(*ex.run.duration_s))
            : std::chrono::nanoseconds::max();
    clock_ = std::make_unique<virtual_clock>(locals_->tasks(), pool_size(ex.run), control_, duration,
                                             tick_commit(*locals_, nullptr, control_, [] { return true; }));
}

lockstep_run::~lockstep_run() {
    if (!finished_) {
        shut_down();
        if (control_.failed()) {
            log_->error("{}", control_.reason());
        }
    }
}

bool lockstep_run::step() {
    if (paced_) {
        const auto now = std::chrono::steady_clock::now();
        if (!start_) {
            start_ = now - clock_->next();
        }
        const auto due = *start_ + clock_->next();
        if (now > due + std::chrono::milliseconds(1)) {
            ++late_;
        }
        std::this_thread::sleep_until(due);
    }
    const bool stepped = clock_->advance();
    if (control_.failed()) {
        throw std::runtime_error(control_.reason());
    }
    return stepped;
}

void lockstep_run::finish() {
    shut_down();
    if (control_.failed()) {
        throw std::runtime_error(control_.reason());
    }
}

void lockstep_run::shut_down() {
    if (finished_) {
        return;
    }
    finished_ = true;
    clock_.reset();  // its pool's threads end before the components go
    locals_->shutdown();
}

run_services& lockstep_run::services() noexcept {
    return locals_->services();
}

}  // namespace maf
