#include "runtime/lockstep.hpp"

#include <limits>
#include <thread>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_sinks.h>

#include "common.hpp"

namespace maf {

struct lockstep_run::local {
    std::unique_ptr<component> target;
    std::unique_ptr<context> ctx;
    task t;
};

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
    const std::string run_id = fmt::format("{}-lockstep", ex.run.name);
    for (const auto& spec : ex.communicators) {
        comms_.push_back(build_communicator(spec, reg, {true, run_id, log_}));
        comms_.back()->open();
    }
    shared_values& shared = options.shared != nullptr ? *options.shared : own_shared_.emplace();
    for (const auto& spec : ex.components) {
        auto l = std::make_unique<local>();
        l->ctx = std::make_unique<context>(
            *comms_[spec.communicator], options.run_dir, log_, identity_of(ex, spec), services_,
            [this](std::string_view reason) { control_.request_stop(std::string(reason)); });
        l->target = build_component(spec, reg, shared, ex.run.seed);
        l->t = task{l->target.get(), l->ctx.get(), spec.period};
        locals_.push_back(std::move(l));
    }
    if (options.prepare) {
        options.prepare(services_);
    }
    for (auto& l : locals_) {
        try {
            l->target->init(*l->ctx);
        } catch (const std::exception& e) {
            shut_down();
            throw std::runtime_error(fmt::format("{}: init: {}", l->ctx->name(), e.what()));
        }
        tasks_.push_back(&l->t);
    }
    const auto duration =
        ex.run.duration_s
            ? std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::duration<double>(*ex.run.duration_s))
            : std::chrono::nanoseconds::max();
    clock_ = std::make_unique<virtual_clock>(tasks_, pool_size(ex.run), control_, duration, [this] {
        for (auto& c : comms_) {
            c->commit();
        }
    });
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
    for (auto* t : tasks_) {
        try {
            t->target->shutdown(*t->ctx);
        } catch (const std::exception& e) {
            control_.fail(t->ctx->name(), fmt::format("shutdown: {}", e.what()));
        }
    }
}

}  // namespace maf
