#pragma once
// The component model: agents, environments and log handlers are stepped by the runtime;
// controllers hold an agent's decision logic.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include <spdlog/logger.h>

#include "maf/communicator.hpp"
#include "maf/config.hpp"

namespace maf {

/// The time of one step: `now` counts from the start of the run, on the run's clock
/// (wall time under the real-time clock, simulated time under the virtual clock).
struct tick {
    std::chrono::nanoseconds now{};
    std::uint64_t index = 0;  ///< how many steps this component made before this one

    [[nodiscard]] double seconds() const noexcept { return std::chrono::duration<double>(now).count(); }
};

/// What the runtime gives a component: its communicator, run directory, log, seed and identity.
class context {
public:
    using stop_function = std::function<void(std::string_view reason)>;

    context(communicator& comm, std::filesystem::path run_dir, std::shared_ptr<spdlog::logger> log, std::uint64_t seed,
            std::string id, std::string name, stop_function stop);

    [[nodiscard]] communicator& comm() const noexcept { return *comm_; }
    /// Where records go; exists before `init`.
    [[nodiscard]] const std::filesystem::path& run_dir() const noexcept { return run_dir_; }
    [[nodiscard]] spdlog::logger& log() const noexcept { return *log_; }
    /// Derived from the run's seed and the component's place in the config: reproducible per component.
    [[nodiscard]] std::uint64_t seed() const noexcept { return seed_; }
    /// The id it publishes under (an agent's `agent_id`, else its config path such as `environments[0]`).
    [[nodiscard]] const std::string& id() const noexcept { return id_; }
    /// For messages: `agents[0] (HelloWorldAgent "A")`.
    [[nodiscard]] const std::string& name() const noexcept { return name_; }
    /// Ends the whole experiment (e.g. an agent whose `total_time` is over).
    void request_stop(std::string_view reason) const { stop_(reason); }
    /// Writes one line to standard output, whole even when other components print at once.
    static void print(std::string_view line);

private:
    communicator* comm_;
    std::filesystem::path run_dir_;
    std::shared_ptr<spdlog::logger> log_;
    std::uint64_t seed_;
    std::string id_;
    std::string name_;
    stop_function stop_;
};

/// Lifecycle of everything the runtime steps. Constructors only parse configuration (so that
/// `maf validate` can build and discard components); side effects belong in `init`.
class component {
public:
    component() = default;
    component(const component&) = delete;
    component& operator=(const component&) = delete;
    virtual ~component() = default;

    /// Once, before the first step.
    virtual void init(context& ctx) { static_cast<void>(ctx); }
    /// At the component's period (`delay` ms in its config); `t.now` is the scheduled time.
    virtual void step(context& ctx, const tick& t) = 0;
    /// Once, after the last step, also when the run stops early; flush records here.
    virtual void shutdown(context& ctx) { static_cast<void>(ctx); }
};

/// An actor with an id and a state; it asks its controller what to do.
class agent : public component {};
/// Publishes the world (walls, points of interest, ...).
class environment : public component {};
/// Reads the shared state and records or shows it.
class log_handler : public component {};

/// Pure decision logic. Concrete controllers derive from `controller_of`.
class controller {
public:
    controller() = default;
    controller(const controller&) = delete;
    controller& operator=(const controller&) = delete;
    virtual ~controller() = default;
    /// Called by its agent's `init`: the one chance to reach the communicator, for controllers whose
    /// input arrives through it (KeyboardController's key events).
    virtual void init(context& ctx) { static_cast<void>(ctx); }
};

/// A controller that maps an `Input` (what the agent perceives) to an `Action`. An agent accepts any
/// controller of the matching `controller_of`, so controllers and agents combine freely.
template <class Input, class Action>
class controller_of : public controller {
public:
    using input_type = Input;
    using action_type = Action;
    [[nodiscard]] virtual Action predict(const Input& input) = 0;
};

/// Immutable values that the components of one run share, built once by the first that asks
/// (lookup tables for ten thousand agents of one kind, say). Owned by the runtime, not process-wide.
class shared_values {
public:
    template <class T, class F>
    [[nodiscard]] std::shared_ptr<const T> get(const std::string& key, F&& make) {
        const std::lock_guard lock(mutex_);
        auto& slot = values_[key];
        if (!slot) {
            slot = std::shared_ptr<const T>(make());
        }
        return std::static_pointer_cast<const T>(slot);
    }

private:
    std::mutex mutex_;
    std::map<std::string, std::shared_ptr<const void>> values_;
};

/// What a component's constructor receives: its `params.config`, for agents the controller that
/// `params.controller` describes, and the run's shared values.
class component_args {
public:
    component_args(config_reader& config, std::unique_ptr<controller> ctrl, std::string controller_path,
                   std::string controller_class, shared_values& shared);

    config_reader& config;
    shared_values& shared;

    /// Takes the configured controller as a `C` (usually a `controller_of<...>`); a missing or
    /// incompatible controller is a config_error naming the controller's path.
    template <class C>
    [[nodiscard]] std::unique_ptr<C> take_controller(std::string_view needed) {
        if (!controller_) {
            throw config_error(controller_path_, "this agent needs a controller (" + std::string(needed) + ")");
        }
        auto* typed = dynamic_cast<C*>(controller_.get());
        if (typed == nullptr) {
            throw config_error(controller_path_ + ".class_name",
                               controller_class_ + " cannot drive this agent: it needs " + std::string(needed));
        }
        static_cast<void>(controller_.release());
        return std::unique_ptr<C>(typed);
    }

    [[nodiscard]] bool has_untaken_controller() const noexcept { return controller_ != nullptr; }
    [[nodiscard]] const std::string& controller_path() const noexcept { return controller_path_; }

private:
    std::unique_ptr<controller> controller_;
    std::string controller_path_;
    std::string controller_class_;
};

}  // namespace maf
