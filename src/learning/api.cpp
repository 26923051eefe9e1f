#include "learning/api.hpp"

#include "learning/dqn_controller.hpp"

extern "C" __attribute__((visibility("default"))) const maf::learning::api* maf_learning_api() {
    static constexpr maf::learning::api entries{
        [](maf::config_reader& config, maf::shared_values& shared) -> std::unique_ptr<maf::controller> {
            return std::make_unique<maf::learning::network_controller>(config, shared,
                                                                       maf::learning::model_head::q_values);
        },
        [](maf::config_reader& config, maf::shared_values& shared) -> std::unique_ptr<maf::controller> {
            return std::make_unique<maf::learning::network_controller>(config, shared,
                                                                       maf::learning::model_head::velocity);
        },
        maf::learning::train,
        maf::learning::evaluate,
        maf::learning::bench_networks,
        maf::learning::write_random_model,
    };
    return &entries;
}
