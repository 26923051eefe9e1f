#pragma once
// WebViewer: the live browser view of a run, as a log handler.

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "maf/component.hpp"
#include "maf/registry.hpp"
#include "viewer/server.hpp"

namespace maf::viewer {

/// WebViewer (config `host` 127.0.0.1, `port` 8080, `delay` ms, optional `field_agent_id`): serves the
/// page and, every step, pushes the agents, the points of interest, the run's status and the watched
/// agents' fields to every browser; passes the browsers' keys on to KeyboardControllers, and its stop button (or
/// Esc) to the run's emergency stop.
class web_viewer final : public log_handler {
public:
    static constexpr double default_delay_ms = 100;
    explicit web_viewer(component_args& args);
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    void step(context& ctx, const tick& t) override;
    void shutdown(context& ctx) override;

private:
    [[nodiscard]] json info() const;
    [[nodiscard]] std::optional<refusal> key(const std::string& agent, const std::string& action);
    void publish(context& ctx, const tick& t, bool running);

    server_options options_;
    std::optional<std::string> field_agent_;
    std::unique_ptr<server> server_;
    std::string experiment_;
    tick last_{};

    std::vector<std::string> ids_;
    std::uint64_t ids_revision_ = 0;

    mutable std::mutex mutex_;  // guards what the server threads read or queue below
    std::set<std::string> keyboard_agents_;
    std::vector<std::pair<std::string, std::string>> keys_;  // (agent, action) to publish
    std::uint64_t key_sequence_ = 0;
};

void register_classes(registry& r);

}  // namespace maf::viewer
