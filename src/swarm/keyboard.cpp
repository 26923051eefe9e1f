#include "swarm/keyboard.hpp"

namespace maf::swarm {

void to_json(json& j, const keyboard_binding& b) {
    j = json{{"agent_id", b.agent_id}, {"hold_to_move", b.hold_to_move}};
}

void from_json(const json& j, keyboard_binding& b) {
    j.at("agent_id").get_to(b.agent_id);
    j.at("hold_to_move").get_to(b.hold_to_move);
}

void to_json(json& j, const keyboard_command& c) {
    j = json{{"action", c.action}, {"sequence", c.sequence}};
}

void from_json(const json& j, keyboard_command& c) {
    j.at("action").get_to(c.action);
    j.at("sequence").get_to(c.sequence);
}

maf::config_keys keyboard::config_keys() {
    return {
        required_key<std::string>("agent_id", "the agent it drives, as the viewer names it"),
        key_of<bool>("hold_to_move", false,
                     "move only while a key is held (false: an action sticks until the next key)"),
    };
}

keyboard::keyboard(config_reader& config)
    : binding_{config.required<std::string>("agent_id"), config.optional<bool>("hold_to_move", false)} {}

void keyboard::init(context& ctx) {
    comm_ = &ctx.comm();
    comm_->publish(keyboard_channel, binding_.agent_id, binding_);
}

action_id keyboard::predict(const drone_observation& o) {
    if (comm_ == nullptr) {
        throw std::logic_error("KeyboardController: its agent did not call init() on it");
    }
    if (const auto command = comm_->read<keyboard_command>(keys_channel, binding_.agent_id)) {
        // The viewer only sends valid actions; anything else (another publisher's) keeps the last one.
        if (const auto k = o.actions->find(command->action)) {
            last_ = action_id::at(*k);
        }
    }
    return last_;
}

}  // namespace maf::swarm
