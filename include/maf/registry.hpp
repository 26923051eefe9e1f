#pragma once
// The registry of every class an experiment can name, and the plugin entry point.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
#include <vector>

#include "maf/communicator.hpp"
#include "maf/component.hpp"
#include "maf/config.hpp"

namespace maf {

/// The kinds of class an experiment names, by the config section that names them.
enum class kind { agent, controller, environment, log_handler, communicator };

[[nodiscard]] std::string_view to_string(kind k) noexcept;

/// What a communicator is built with besides its config.
struct communicator_options {
    std::string run_id;                   ///< unique per run; communicators that outlive a run keep its keys apart
    std::shared_ptr<spdlog::logger> log;  ///< for warnings such as reconnect attempts; may be null
};

using component_factory = std::function<std::unique_ptr<component>(component_args&)>;
using controller_factory = std::function<std::unique_ptr<controller>(config_reader&, shared_values&)>;
using communicator_factory = std::function<std::unique_ptr<communicator>(config_reader&, const communicator_options&)>;

/// One registered class.
struct registration {
    kind what = kind::agent;
    std::string name;
    std::string description;  ///< one line, shown by `maf plugins`
    std::string origin;       ///< "built-in" or the plugin's path
    std::variant<component_factory, controller_factory, communicator_factory> factory;
    double default_delay_ms = 1000;  ///< the period when the config gives no `delay` (T::default_delay_ms)
    /// The config keys it declares (T::config_keys(), with a component's `delay` first), which its config reader
    /// checks its reads against; null: it declares none, and its reads are not checked.
    std::shared_ptr<const config_keys> keys;
    /// The space an agent moves in, for those that say (T::dimensions): 2 for VirtualDrone2D and CFDrone2D, 3
    /// for VirtualDrone3D and CFDrone3D; 0 otherwise. Front ends that size spaces before a run read it.
    int dimensions = 0;
};

/// Classes by name. Owned by a runtime (not a process-wide singleton); a plugin's classes stay
/// usable while the registry that loaded it lives.
class registry {
public:
    registry();
    registry(const registry&) = delete;
    registry& operator=(const registry&) = delete;
    ~registry();

    /// Registers `T` under `name`; its kind follows from its base class. Component types are built
    /// from `component_args&`, controllers from `config_reader&` (or `(config_reader&, shared_values&)`, for
    /// those that share what they load, such as a model, with the other copies), communicators from
    /// `(config_reader&, const communicator_options&)`. A component's period defaults to
    /// `T::default_delay_ms` when it declares one, else 1000 ms. Its config keys are `T::config_keys()` when it
    /// declares them (maf/config.hpp). A name already taken is an error.
    template <class T>
    void add(std::string name, std::string description) {
        std::shared_ptr<const config_keys> keys;
        if constexpr (requires { T::config_keys(); }) {
            keys = std::make_shared<const config_keys>(T::config_keys());
        }
        if constexpr (std::is_base_of_v<communicator, T>) {
            add(kind::communicator, std::move(name), std::move(description),
                communicator_factory([](config_reader& c, const communicator_options& o) {
                    return std::unique_ptr<communicator>(std::make_unique<T>(c, o));
                }),
                1000, std::move(keys));
        } else if constexpr (std::is_base_of_v<controller, T>) {
            add(kind::controller, std::move(name), std::move(description),
                controller_factory([](config_reader& c, [[maybe_unused]] shared_values& shared) {
                    if constexpr (std::is_constructible_v<T, config_reader&, shared_values&>) {
                        return std::unique_ptr<controller>(std::make_unique<T>(c, shared));
                    } else {
                        return std::unique_ptr<controller>(std::make_unique<T>(c));
                    }
                }),
                1000, std::move(keys));
        } else {
            static_assert(std::is_base_of_v<component, T>, "T must derive from a maf base class");
            constexpr kind k = std::is_base_of_v<agent, T>         ? kind::agent
                               : std::is_base_of_v<environment, T> ? kind::environment
                                                                   : kind::log_handler;
            static_assert(
                std::is_base_of_v<agent, T> || std::is_base_of_v<environment, T> || std::is_base_of_v<log_handler, T>,
                "a component derives from maf::agent, maf::environment or maf::log_handler");
            double delay_ms = 1000;
            if constexpr (requires { T::default_delay_ms; }) {
                delay_ms = T::default_delay_ms;
            }
            add(k, std::move(name), std::move(description),
                component_factory([](component_args& a) { return std::unique_ptr<component>(std::make_unique<T>(a)); }),
                delay_ms, std::move(keys));
            if constexpr (requires { T::dimensions; }) {
                entries_.back().dimensions = T::dimensions;
            }
        }
    }

    void add(kind what, std::string name, std::string description,
             std::variant<component_factory, controller_factory, communicator_factory> factory,
             double default_delay_ms = 1000, std::shared_ptr<const config_keys> keys = nullptr);

    /// Loads a plugin: a shared library exporting `maf_plugin_abi` and `maf_register_plugin`
    /// (write them with MAF_PLUGIN, maf/plugin.hpp). Throws std::runtime_error saying what went wrong.
    void load_plugin(const std::filesystem::path& library);

    [[nodiscard]] const registration* find(kind what, std::string_view name) const;
    /// Names of one kind, sorted, for "known classes are ..." messages.
    [[nodiscard]] std::vector<std::string> names(kind what) const;
    /// Everything, sorted by kind then name.
    [[nodiscard]] std::vector<const registration*> all() const;

private:
    struct library;
    std::vector<registration> entries_;
    std::string origin_ = "built-in";
    std::vector<std::unique_ptr<library>> libraries_;
};

}  // namespace maf
