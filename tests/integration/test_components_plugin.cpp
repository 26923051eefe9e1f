// Components that misbehave on purpose, and the least a communicator can be, loaded as a plugin by the tests.

#include <chrono>
#include <map>
#include <mutex>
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

/// Never returns from its step number `stuck_at`: a controller that sleeps or loops for ever.
class stuck_agent final : public maf::agent {
public:
    explicit stuck_agent(maf::component_args& args) : stuck_at_(args.config.optional<unsigned>("stuck_at", 2)) {
        static_cast<void>(args.config.required<std::string>("agent_id"));
    }
    void step(maf::context&, const maf::tick& t) override {
        while (t.index + 1 >= stuck_at_) {
            std::this_thread::sleep_for(std::chrono::seconds(1));
        }
    }

private:
    unsigned stuck_at_;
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
    maf::swarm::action_id predict(const maf::swarm::drone_observation&) override {
        if (++predictions_ >= fail_at_) {
            throw std::runtime_error("controller crashed");
        }
        return maf::swarm::action::stop;
    }

private:
    unsigned fail_at_;
    unsigned predictions_ = 0;
};

/// What docs/plugins.md asks of a communicator and nothing more: publish, read, the stop signal. No batches, no
/// places, no derive of its own, no staging: the runtime stages (the conformance suite and a virtual-clock run
/// check that this is enough).
class minimal_communicator final : public maf::communicator {
public:
    minimal_communicator(maf::config_reader&, const maf::communicator_options&) {}
    void request_stop(std::string_view) override {
        const std::lock_guard lock(mutex_);
        stopped_ = true;
    }
    [[nodiscard]] bool stop_requested() override {
        const std::lock_guard lock(mutex_);
        return stopped_;
    }
    [[nodiscard]] bool crosses_processes() const noexcept override { return false; }
    void clear() override {
        const std::lock_guard lock(mutex_);
        channels_.clear();
    }
    [[nodiscard]] std::string describe() const override { return "minimal"; }

protected:
    void do_publish(std::string_view channel, std::string_view id, std::shared_ptr<const void> state,
                    const maf::codec& c) override {
        const std::lock_guard lock(mutex_);
        channels_[std::string(channel)][std::string(id)] = {std::move(state), &c};
    }
    std::vector<maf::erased_entry> do_read_all(std::string_view channel, const maf::codec& c) override {
        const std::lock_guard lock(mutex_);
        std::vector<maf::erased_entry> out;
        if (const auto ch = channels_.find(channel); ch != channels_.end()) {
            for (const auto& [id, s] : ch->second) {
                out.push_back({id, checked(channel, id, s, c)});
            }
        }
        return out;
    }
    std::shared_ptr<const void> do_read(std::string_view channel, std::string_view id, const maf::codec& c) override {
        const std::lock_guard lock(mutex_);
        const auto ch = channels_.find(channel);
        if (ch == channels_.end()) {
            return nullptr;
        }
        const auto s = ch->second.find(id);
        return s == ch->second.end() ? nullptr : checked(channel, id, s->second, c);
    }

private:
    using stored = std::pair<std::shared_ptr<const void>, const maf::codec*>;
    static std::shared_ptr<const void> checked(std::string_view channel, std::string_view id, const stored& s,
                                               const maf::codec& c) {
        if (s.second->type != c.type) {
            throw maf::communicator_error(std::string(id) + " on " + std::string(channel) + " is a " +
                                          std::string(s.second->type_name) + ", read as a " + std::string(c.type_name));
        }
        return s.first;
    }
    std::mutex mutex_;
    std::map<std::string, std::map<std::string, stored, std::less<>>, std::less<>> channels_;
    bool stopped_ = false;
};

}  // namespace

MAF_PLUGIN(registry) {
    registry.add<minimal_communicator>("MinimalCommunicator", "test: a communicator with only what the SDK requires");
    registry.add<failing_controller>("FailingController", "test: a drone controller that throws mid-flight");
    registry.add<failing_agent>("FailingAgent", "test: throws from a step");
    registry.add<stopping_agent>("StoppingAgent", "test: asks the run to stop");
    registry.add<slow_logger>("SlowLogger", "test: takes long to shut down");
    registry.add<stuck_agent>("StuckAgent", "test: a step that never returns");
}
