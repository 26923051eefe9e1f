// Components that misbehave on purpose, loaded as a plugin by the integration tests.

#include <chrono>
#include <stdexcept>
#include <thread>

#include <maf/plugin.hpp>

#include "maf/swarm/controller.hpp"

namespace {

/// Throws from its step number `fail_at`.
class failing_agent final : public maf::agent {
public:
    explicit failing_agent(maf::component_args& args) : fail_at_(args.config.optional<unsigned>("fail_at", 2)) {
        static_cast<void>(args.config.required<std::string>("agent_id"));
    }
    void step(maf::context&, const maf::tick& t) override {
        if (t.index + 1 >= fail_at_) {
            throw std::runtime_error("sensor unplugged");
        }
    }

private:
    unsigned fail_at_;
};

/// Asks the run to stop at its step number `stop_at`.
class stopping_agent final : public maf::agent {
public:
    explicit stopping_agent(maf::component_args& args) : stop_at_(args.config.optional<unsigned>("stop_at", 2)) {
        static_cast<void>(args.config.required<std::string>("agent_id"));
    }
    void step(maf::context& ctx, const maf::tick& t) override {
        if (t.index + 1 >= stop_at_) {
            ctx.request_stop("mission complete");
        }
    }

private:
    unsigned stop_at_;
};

/// Takes `shutdown_s` seconds to shut down.
class slow_logger final : public maf::log_handler {
public:
    explicit slow_logger(maf::component_args& args) : seconds_(args.config.optional<double>("shutdown_s", 60)) {}
    void step(maf::context&, const maf::tick&) override {}
    void shutdown(maf::context&) override { std::this_thread::sleep_for(std::chrono::duration<double>(seconds_)); }

private:
    double seconds_;
};

/// A drone controller that hovers (STOP) and throws at its prediction number `fail_at`: a controller
/// that dies mid-flight.
class failing_controller final : public maf::swarm::drone_controller {
public:
    explicit failing_controller(maf::config_reader& config) : fail_at_(config.optional<unsigned>("fail_at", 30)) {}
    maf::swarm::action predict(const maf::swarm::drone_observation&) override {
        if (++predictions_ >= fail_at_) {
            throw std::runtime_error("controller crashed");
        }
        return maf::swarm::action::stop;
    }

private:
    unsigned fail_at_;
    unsigned predictions_ = 0;
};

}  // namespace

MAF_PLUGIN(registry) {
    registry.add<failing_controller>("FailingController", "test: a drone controller that throws mid-flight");
    registry.add<failing_agent>("FailingAgent", "test: throws from a step");
    registry.add<stopping_agent>("StoppingAgent", "test: asks the run to stop");
    registry.add<slow_logger>("SlowLogger", "test: takes long to shut down");
}
