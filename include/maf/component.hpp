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
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <typeindex>
#include <utility>
#include <vector>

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

/// Who a component is in its run, as the runtime tells it.
struct component_identity {
    std::string id;                     ///< what it publishes under: an agent's `agent_id`, else its config path
    std::string name;                   ///< for messages: `agents[0] (HelloWorldAgent "A")`
    std::string experiment;             ///< the experiment's name (`run.name`, by default the config file's stem)
    std::chrono::nanoseconds period{};  ///< between its steps: its config's `delay` or its class's default
    std::uint64_t seed = 0;             ///< from the run's seed and its place in the config: reproducible per component
};

/// Objects of one run keyed by name, made by the first component that asks and handed to the others.
/// `shared_values` and `run_services` are its two uses.
template <class Pointee>
class keyed_store {
public:
    /// The object under `key`, made by `make()` (a `std::shared_ptr<T>` or something convertible to it) if
    /// there is none yet. Asking for one key with two types is a programming error (std::logic_error).
    template <class T, class F>
    [[nodiscard]] std::shared_ptr<T> get(const std::string& key, F&& make) {
        const std::lock_guard lock(mutex_);
        auto& slot = values_[key];
        if (!slot.value) {
            slot = {std::shared_ptr<T>(make()), typeid(T)};
        } else if (slot.type != typeid(T)) {
            throw std::logic_error("\"" + key + "\" holds another type than the one asked for");
        }
        return std::static_pointer_cast<T>(slot.value);
    }

private:
    struct slot_type {
        std::shared_ptr<Pointee> value;
        std::type_index type = typeid(void);
    };
    std::mutex mutex_;
    std::map<std::string, slot_type, std::less<>> values_;
};

/// Immutable values that the components of one run share, built once by the first that asks (the
/// perception's lookup tables for ten thousand drones, a placement's positions). Owned by the runtime,
/// not process-wide; available from construction on, so `maf validate` builds them too.
class shared_values {
public:
    template <class T, class F>
    [[nodiscard]] std::shared_ptr<const T> get(const std::string& key, F&& make) {
        return store_.get<const T>(key, std::forward<F>(make));
    }

private:
    keyed_store<const void> store_;
};

/// The emergency stop of one run in one process (run_services::emergency): SIGQUIT, the viewer's stop button or a
/// component pulls it. What moves hardware listens and cuts it at once (CFDrone2D: every motor off), then the run
/// fails, saying why. Thread-safe; listeners run on the puller's thread.
class emergency_stop {
public:
    using listener = std::function<void(const std::string& why)>;
    /// Runs `l` when the stop is pulled, or at once when it was.
    void listen(listener l);
    /// Pulls it: the listeners run in the order they came, then what the runtime set with `on_pull`. Only the first
    /// pull counts.
    void pull(const std::string& why);
    [[nodiscard]] bool pulled() const;
    /// What ends the run after the listeners (set by the runtime).
    void on_pull(listener end_run);

private:
    mutable std::mutex mutex_;
    std::vector<listener> listeners_;
    listener end_run_;
    std::optional<std::string> why_;
};

/// Mutable objects that live for one run of one process and serve several components (the Crazyradio
/// dongles, the fleet that lands every Crazyflie at once). Reached from `init` on through the context;
/// each service is thread-safe itself, since components call it concurrently.
class run_services {
public:
    template <class T, class F>
    [[nodiscard]] std::shared_ptr<T> get(const std::string& key, F&& make) {
        return store_.get<T>(key, std::forward<F>(make));
    }
    /// The run's emergency stop in this process.
    [[nodiscard]] emergency_stop& emergency() noexcept { return emergency_; }

private:
    keyed_store<void> store_;
    emergency_stop emergency_;
};

/// What the runtime gives a component from `init` on: its communicator, run directory, log, identity and
/// the run's services. The context outlives the component's `shutdown`.
class context {
public:
    using stop_function = std::function<void(std::string_view reason)>;

    context(communicator& comm, std::filesystem::path run_dir, std::shared_ptr<spdlog::logger> log,
            component_identity who, run_services& services, stop_function stop);

    [[nodiscard]] communicator& comm() const noexcept { return *comm_; }
    /// Where records go; exists before `init`.
    [[nodiscard]] const std::filesystem::path& run_dir() const noexcept { return run_dir_; }
    [[nodiscard]] spdlog::logger& log() const noexcept { return *log_; }
    /// The same logger, for components that hand it to threads of their own.
    [[nodiscard]] const std::shared_ptr<spdlog::logger>& log_ptr() const noexcept { return log_; }
    [[nodiscard]] std::uint64_t seed() const noexcept { return who_.seed; }
    [[nodiscard]] const std::string& id() const noexcept { return who_.id; }
    [[nodiscard]] const std::string& name() const noexcept { return who_.name; }
    [[nodiscard]] const std::string& experiment() const noexcept { return who_.experiment; }
    [[nodiscard]] std::chrono::nanoseconds period() const noexcept { return who_.period; }
    [[nodiscard]] double period_s() const noexcept { return std::chrono::duration<double>(who_.period).count(); }
    [[nodiscard]] run_services& services() const noexcept { return *services_; }
    /// Ends the whole experiment (e.g. an agent whose `total_time` is over).
    void request_stop(std::string_view reason) const { stop_(reason); }
    /// Says what the component did and why, where it matters after the run (a drone that landed on a low
    /// battery): a warning in the log, and a line under the component in summary.json's `notes`. Thread-safe.
    void note(std::string_view text) const;
    /// The notes so far, in order.
    [[nodiscard]] std::vector<std::string> notes() const;
    /// Writes one line to standard output, whole even when other components print at once.
    static void print(std::string_view line);

private:
    communicator* comm_;
    std::filesystem::path run_dir_;
    std::shared_ptr<spdlog::logger> log_;
    component_identity who_;
    run_services* services_;
    stop_function stop_;
    mutable std::mutex notes_mutex_;
    mutable std::vector<std::string> notes_;
};

/// Lifecycle of everything the runtime steps.
///
/// - The constructor only reads the configuration (through `component_args`) and checks it: `maf validate`
///   builds every component once and discards it, so a constructor must not open files, sockets or threads.
///   A config mistake is a `config_error` (exit status 2, nothing started).
/// - `init` runs once, before the component's first step, on the thread that starts its process; side
///   effects (files, connections, threads) start here. The Thread components of the root are all initialised,
///   in config order, before any of them steps; a Process worker initialises in its own process, at its own
///   time. An exception fails the run: the components after it are not initialised, none steps, and
///   `shutdown` is called on those whose `init` succeeded.
/// - `step` runs at the component's period (`context::period`). The runtime never runs two steps of one
///   component at once, but different components step concurrently on a thread pool, and one component's
///   steps may run on different threads: keep state in the component, share it only through the
///   communicator or a thread-safe service. An exception fails the run, which then stops.
/// - `shutdown` runs once, after the last step (also when the run stops early, on Ctrl-C, a failure or
///   `request_stop`), for every component whose `init` succeeded; flush records here. An exception in it is
///   reported and fails the run, and the other components still shut down.
/// - The destructor runs after every component's `shutdown`.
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
    /// Roughly what the component will hold while it runs (buffers, fields, tables it makes in init), in
    /// bytes. `maf validate` and `maf run` add these up and refuse a run that does not fit in the memory the
    /// machine has available; a component that holds little keeps the default, 0.
    [[nodiscard]] virtual std::size_t memory_bytes() const { return 0; }
    /// Roughly what one step publishes, in bytes (its state's values, before encoding). `maf validate` adds up
    /// what the components of worker processes publish a second, which crosses processes through the
    /// communicator; a component that publishes little keeps the default, 0.
    [[nodiscard]] virtual std::size_t published_bytes() const { return 0; }
};

/// An actor with an id and a state; it asks its controller what to do.
class agent : public component {};

/// A component whose copies (the components of one `count` entry) can step together as a block
/// (docs/kernel.md). The runtime puts each later copy that the first `joins` into the first's block, and steps
/// the block in ranges, in parallel on its pool: one `step_block` call per range instead of one `step` per copy,
/// so that what a range shares (the tick's reads, one batch of publishes) is done once. The copies are
/// initialised and shut down one by one as before. What a block records must be what its copies record when
/// each steps on its own (run setting `"blocks": false`), which stays the reference.
class block_steppable {
public:
    block_steppable() = default;
    block_steppable(const block_steppable&) = delete;
    block_steppable& operator=(const block_steppable&) = delete;
    virtual ~block_steppable() = default;

    /// Whether `other`, a later copy of this one's entry, can step in this one's block.
    [[nodiscard]] virtual bool joins(const component& other) const = 0;
    /// Steps `members[i]` (this component among them, or not) with `contexts[i]`, their own contexts; `range`
    /// is the context of the range itself, whose communicator takes the range's publishes as one batch.
    /// An exception fails the run, and should name the member that threw.
    virtual void step_block(std::span<component* const> members, std::span<context* const> contexts, context& range,
                            const tick& t) = 0;
};
/// Publishes the world (walls, points of interest, ...).
class environment : public component {};
/// Reads the shared state and records or shows it.
class log_handler : public component {};

/// Pure decision logic. Concrete controllers derive from `controller_of`; their constructor reads the
/// controller's `params.config` (a `config_reader&`). The agent that owns a controller calls it from its own
/// `init` and `step`, so a controller is never called from two threads at once.
class controller {
public:
    controller() = default;
    controller(const controller&) = delete;
    controller& operator=(const controller&) = delete;
    virtual ~controller() = default;
    /// Called by its agent's `init`: the one chance to reach the communicator, for controllers whose
    /// input arrives through it (KeyboardController's key events).
    virtual void init(context& ctx) { static_cast<void>(ctx); }
    /// As component::memory_bytes: what the controller holds while it runs (a model, its inputs); the agent
    /// that owns it adds it to its own.
    [[nodiscard]] virtual std::size_t memory_bytes() const { return 0; }
};

/// A controller that maps an `Input` (what the agent perceives) to an `Action`. An agent accepts any
/// controller of the matching `controller_of`, so controllers and agents combine freely.
template <class Input, class Action>
class controller_of : public controller {
public:
    using input_type = Input;
    using action_type = Action;
    [[nodiscard]] virtual Action predict(const Input& input) = 0;
    /// Called by agents that perceive ahead of deciding (VirtualDrone2D at the end of its step, CFDrone2D
    /// just before `predict`) with what their next `predict` receives, so that a controller can start its
    /// work early and batch it with other agents' (DQNController evaluates a process's drones together).
    virtual void observe(const Input& input) { static_cast<void>(input); }
};

/// Which copy of its config entry a component is: an entry with `"count": N` makes N components, and the
/// runtime replaces `{i}` in its `agent_id` by the index. Position rules and the like are the component's.
struct copy_info {
    std::size_t index = 0;
    std::size_t count = 1;
    std::string entry;  ///< the entry's config path, the same for every copy: `agents[0]`
};

/// What a component's constructor receives: its `params.config`, for agents the controller that
/// `params.controller` describes, the run's shared values, which copy of its entry it is and the run's seed.
class component_args {
public:
    component_args(config_reader& config, std::unique_ptr<controller> ctrl, std::string controller_path,
                   std::string controller_class, shared_values& shared, copy_info copy, std::uint64_t run_seed);

    config_reader& config;
    shared_values& shared;
    const copy_info copy;
    const std::uint64_t run_seed;  ///< `run.seed`: the default seed of the component's random choices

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
