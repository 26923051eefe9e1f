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

/// What the library offers, as plain function pointers (the same compiler builds both sides).
struct api {
    /// Builds a DQNController (the registry's factory for it).
    std::unique_ptr<controller> (*make_dqn_controller)(config_reader& config, shared_values& shared);
    nlohmann::json (*train)(const std::filesystem::path& file, const train_options& options, registry& reg);
    nlohmann::json (*evaluate)(const std::filesystem::path& model, const std::filesystem::path& experiment,
                               const eval_options& options, registry& reg);
    nlohmann::json (*bench_networks)(unsigned threads);
    void (*write_random_model)(const std::filesystem::path& file, const input_spec& input, std::uint64_t seed);
};

}  // namespace maf::learning

/// The library's one exported symbol that front ends look up.
extern "C" const maf::learning::api* maf_learning_api();
