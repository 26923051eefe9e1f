#pragma once
// KeyboardController: a drone driven by a person at the web viewer, through the communicator.

#include <cstdint>
#include <string>
#include <string_view>

#include "maf/communicator.hpp"
#include "maf/swarm/controller.hpp"

namespace maf::swarm {

/// Where KeyboardControllers announce themselves (one `keyboard_binding` per driven agent id).
inline constexpr std::string_view keyboard_channel = "maf.keyboard";
/// Where the viewer publishes key commands (one `keyboard_command` per driven agent id).
inline constexpr std::string_view keys_channel = "maf.keys";

/// A KeyboardController's announcement: which agent it drives and how keys behave.
struct keyboard_binding {
    static constexpr std::string_view type_name = "maf.KeyboardBinding";
    std::string agent_id;
    bool hold_to_move = false;  ///< the action ends when the keys are released (else it sticks)
};
void to_json(json& j, const keyboard_binding& b);
void from_json(const json& j, keyboard_binding& b);

/// The latest keys a person pressed for one agent, as an action of its table ("FRONT", "UP_FRONT", "STOP", ...).
struct keyboard_command {
    static constexpr std::string_view type_name = "maf.KeyboardCommand";
    std::string action = "STOP";
    std::uint64_t sequence = 0;  ///< counts the commands sent, so a repeated key still shows as new
};
void to_json(json& j, const keyboard_command& c);
void from_json(const json& j, keyboard_command& c);

/// The reference's KeyboardController (config `agent_id`, the agent it drives; `hold_to_move`, default
/// false): the action of the latest key command, which sticks until the next one (STOP before any).
/// The keys arrive through the communicator, so the agent may run in any process.
class keyboard final : public drone_controller {
public:
    explicit keyboard(config_reader& config);
    [[nodiscard]] static maf::config_keys config_keys();
    void init(context& ctx) override;
    [[nodiscard]] action_id predict(const drone_observation& o) override;

private:
    keyboard_binding binding_;
    communicator* comm_ = nullptr;
    action_id last_ = action::stop;
};

}  // namespace maf::swarm
