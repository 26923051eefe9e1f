#pragma once
// The entry points of maf_learning for front ends that load it only when it is needed (apps/builtins'
// learning_library): libtorch takes most of a second to start, which every maf command and every Process
// worker would otherwise pay.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "learning/model.hpp"
#include "learning/train.hpp"
#include "maf/component.hpp"
#include "maf/config.hpp"

namespace maf::learning {

/// The config keys of a network's input (as read_input_spec reads them).
[[nodiscard]] inline config_keys network_input_keys() {
    return {
        key_of<std::string>("input", "pooled",
                            "what the network sees: pooled (one value per action) or field (the full field)"),
        key_of<int>("frames", 1, "with input field: this many latest fields stacked, 1 to 64"),
        key_of<int>("dimensions", 2, "the drones' and the network's: 2 (9 actions) or 3 (27 actions)"),
    };
}

/// DQNController's config keys, declared here so that the registry has them without opening the library.
[[nodiscard]] inline config_keys dqn_controller_keys() {
    config_keys keys{
        required_key<std::string>(
            "model", "the TorchScript Q-network (model.pt of maf train), relative to the working directory"),
        key_of<double>("epsilon", 0.0, "probability of a uniformly random action each step, 0 to 1"),
    };
    for (auto& k : network_input_keys()) {
        keys.push_back(std::move(k));
    }
    return keys;
}

/// ActorController's config keys.
[[nodiscard]] inline config_keys actor_controller_keys() {
    config_keys keys{
        required_key<std::string>(
            "model", "the TorchScript actor (model.pt of maf train's td3), relative to the working directory"),
        key_of<double>("max_speed", 0.5, "m/s: the velocity of an actor's output 1 on an axis"),
        key_of<double>("noise", 0.0, "deviation of gaussian noise on the actor's [-1, 1] outputs, 0 to 2"),
    };
    for (auto& k : network_input_keys()) {
        keys.push_back(std::move(k));
    }
    return keys;
}

/// What the library offers, as plain function pointers (the same compiler builds both sides).
struct api {
    /// Builds a DQNController (the registry's factory for it).
    std::unique_ptr<controller> (*make_dqn_controller)(config_reader& config, shared_values& shared);
    /// Builds an ActorController.
    std::unique_ptr<controller> (*make_actor_controller)(config_reader& config, shared_values& shared);
    nlohmann::json (*train)(const std::filesystem::path& file, const train_options& options, registry& reg);
    nlohmann::json (*evaluate)(const std::filesystem::path& model, const std::filesystem::path& experiment,
                               const eval_options& options, registry& reg);
    nlohmann::json (*bench_networks)(unsigned threads);
    void (*write_random_model)(const std::filesystem::path& file, const input_spec& input, std::uint64_t seed,
                               model_head head);
};

}  // namespace maf::learning

/// The library's one exported symbol that front ends look up.
extern "C" const maf::learning::api* maf_learning_api();
