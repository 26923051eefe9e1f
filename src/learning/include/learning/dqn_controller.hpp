#pragma once
// DQNController and ActorController: drone controllers that fly a network (docs/learning.md,
// docs/continuous-actions.md).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include "learning/model.hpp"
#include "maf/component.hpp"
#include "maf/swarm/controller.hpp"

namespace maf::learning {

class q_batch;

/// A drone flown by a network of `head`: DQNController (Q-values: the greedy action of the table) or
/// ActorController (an actor: a velocity). Config: `model` (a TorchScript file, relative to the working
/// directory), `input` ("pooled" or "field"), `frames` (field only), `dimensions`; DQNController's `epsilon`,
/// ActorController's `noise` (both exploration, 0 by default) and `max_speed`. The model is loaded and checked
/// once per run for all drones that name it, so `maf validate` refuses a wrong shape; the drones of a
/// process that share a model are evaluated together (one forward pass per tick).
class network_controller final : public swarm::drone_controller, public swarm::pooling_controller {
public:
    network_controller(config_reader& config, shared_values& shared, model_head head);
    ~network_controller() override;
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
    model_head head_;
    double exploration_;
    double speed_ = 0;
    std::shared_ptr<const q_model> model_;
    std::shared_ptr<q_batch> batch_;
    std::size_t slot_ = 0;
    bool observed_ = false;  // observe() came before this predict()
    std::size_t memory_bytes_ = 0;
};

}  // namespace maf::learning
