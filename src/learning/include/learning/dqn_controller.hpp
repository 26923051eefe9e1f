#pragma once
// DQNController: a drone controller that flies a Q-network (docs/learning.md).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include "learning/model.hpp"
#include "maf/component.hpp"
#include "maf/swarm/controller.hpp"

namespace maf::learning {

class q_batch;

/// Config: `model` (a TorchScript file, relative to the working directory), `input` ("pooled" or
/// "field"), `frames` (field only), `epsilon` (exploration, 0 by default). The model is loaded and checked
/// once per run for all drones that name it, so `maf validate` refuses a wrong shape; the drones of a
/// process that share a model are evaluated together (one forward pass per tick).
class dqn_controller final : public swarm::drone_controller, public swarm::pooling_controller {
public:
    dqn_controller(config_reader& config, shared_values& shared);
    ~dqn_controller() override;
    void init(context& ctx) override;
    void observe(const swarm::drone_observation& o) override;
    [[nodiscard]] swarm::action_id predict(const swarm::drone_observation& o) override;
    /// The `pooled` input is defined on sum pooling.
    [[nodiscard]] swarm::reward pooling() const noexcept override { return swarm::reward::sum; }
    [[nodiscard]] std::size_t memory_bytes() const override { return memory_bytes_; }

    /// The run service key of the batch that evaluates `model` for `input`: a training loop provides its
    /// own batch (the network being trained) under it.
    [[nodiscard]] static std::string batch_key(const std::filesystem::path& model, const input_spec& input);

private:
    std::filesystem::path model_path_;
    input_spec input_;
    double epsilon_;
    std::shared_ptr<const q_model> model_;
    std::shared_ptr<q_batch> batch_;
    std::size_t slot_ = 0;
    bool observed_ = false;  // observe() came before this predict()
    std::size_t memory_bytes_ = 0;
};

}  // namespace maf::learning
