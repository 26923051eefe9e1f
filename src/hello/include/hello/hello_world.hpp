#pragma once
// The paper's Hello World experiment: an agent and its controller say hello, the environment
// collects the agents' messages and adds its own, the logger prints and records the result.

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>

#include "maf/component.hpp"
#include "maf/registry.hpp"

namespace maf::hello_world {

/// What HelloWorldAgent and HelloWorldEnvironment publish: their counter and their message.
struct state {
    static constexpr std::string_view type_name = "HelloWorldState";
    std::int64_t counter = 0;
    std::string message;
};
void to_json(json& j, const state& s);
void from_json(const json& j, state& s);

inline constexpr std::string_view agents_channel = "agents";
inline constexpr std::string_view environments_channel = "environments";

/// Counts its calls and says `[HelloWorldController says hello N]`.
class controller final : public controller_of<state, std::string> {
public:
    explicit controller(config_reader& config);
    [[nodiscard]] static maf::config_keys config_keys() { return {}; }
    [[nodiscard]] std::string predict(const state& input) override;

private:
    std::int64_t counter_ = 0;
};

/// Asks its controller, appends `[HelloWorldAgent says hello N]`, publishes on "agents".
class agent final : public maf::agent {
public:
    explicit agent(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void step(context& ctx, const tick& t) override;

private:
    std::unique_ptr<controller_of<state, std::string>> controller_;
    std::string agent_id_;
    state state_;
};

/// Joins every agent's latest message and appends `[HelloWorldEnvironment says hello N]`.
class environment final : public maf::environment {
public:
    explicit environment(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys() { return {}; }
    void step(context& ctx, const tick& t) override;

private:
    state state_;
};

/// Prints each environment message and appends it to `hello_world.csv` (time_s,environment,message).
class logger final : public log_handler {
public:
    explicit logger(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    void shutdown(context& ctx) override;

private:
    std::ofstream out_;
};

void register_classes(registry& r);

}  // namespace maf::hello_world
