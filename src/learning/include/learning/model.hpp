#pragma once
// Q-networks as TorchScript files: what DQNController runs and `maf train` writes (docs/learning.md).
// This header keeps libtorch out of its users' builds.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "maf/config.hpp"
#include "maf/swarm/action.hpp"
#include "maf/swarm/controller.hpp"

namespace maf::learning {

/// What a Q-network sees of a drone (docs/learning.md, "Input"), for drones that move in `dimensions`:
/// - `pooled`: the pooled sums of the field divided by the cells of a pooled block (the block means), one per
///   action: shape [batch, 9] in 2D, [batch, 27] in 3D;
/// - `field`: the last `frames` fields, oldest first, shape [batch, frames, 84, 84] (3D: [batch, frames, 84, 84,
///   84]).
/// The network maps it to one Q-value per action of the drones' table, in table order.
struct input_spec {
    enum class kind { pooled, field };
    kind what = kind::pooled;
    int frames = 1;
    int size = 84;
    int dimensions = 2;

    /// The drones' actions: the network's outputs.
    [[nodiscard]] const swarm::action_table& actions() const noexcept { return swarm::table_for(dimensions); }

    /// Floats per drone.
    [[nodiscard]] std::size_t values() const noexcept;
    /// The tensor shape of a batch, e.g. [batch, 9].
    [[nodiscard]] std::vector<std::int64_t> shape(std::int64_t batch) const;
    /// "pooled" or "field with 12 frames" ("3D pooled", "3D field with 1 frame").
    [[nodiscard]] std::string describe() const;
    friend bool operator==(const input_spec&, const input_spec&) = default;
};

/// `input` ("pooled" or "field"), `frames` (field only, >= 1) and `dimensions` (2 or 3) of a config.
[[nodiscard]] input_spec read_input_spec(config_reader& config);

/// A model that cannot be used: a missing or corrupt file, or a forward that does not map the input to
/// one Q-value per action. The message names the file and, for shapes, the expected and the found.
class model_error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// Appends drone observations to a batch in the layout of an `input_spec`. One per drone: it keeps the
/// drone's last frames.
class input_encoder {
public:
    explicit input_encoder(input_spec spec);
    /// Writes the input for `o` into `out` (`spec.values()` floats); the first field fills every frame.
    void encode(const swarm::drone_observation& o, std::span<float> out);

private:
    input_spec spec_;
    std::vector<float> frames_;  // frames x size^dimensions, oldest first
    bool seen_ = false;
};

/// The pooled block means of a field of `input`'s size and dimensions (the `pooled` input of a recorded field):
/// 9 of a size x size field, 27 of a size^3 one.
void encode_pooled(std::span<const float> field, const input_spec& input, std::span<float> out);

/// What a network's `forward` returns per drone.
enum class model_head {
    q_values,  ///< one Q-value per action of the drones' table, in table order (DQNController)
    velocity,  ///< a velocity as a fraction of the drone's speed per axis, in [-1, 1]^dimensions (ActorController)
};

/// The outputs per drone of a network with `head` for `input`: 9 or 27 Q-values, or 2 or 3 velocity components.
[[nodiscard]] std::size_t head_outputs(model_head head, const input_spec& input) noexcept;

/// The head of the TorchScript file `file` for `input`, told by its output's width (9 or 27 Q-values, 2 or 3
/// velocity components). Throws model_error.
[[nodiscard]] model_head read_head(const std::filesystem::path& file, const input_spec& input);

/// A policy network: a TorchScript module whose `forward` maps a batch of inputs to [batch, outputs] (its
/// head's): Q-values in the order of the drones' action table (docs/perception.md, docs/perception-3d.md), or
/// an actor's velocities (docs/continuous-actions.md).
class q_model {
public:
    /// Loads `file` and checks, with a zero batch of 2, that `forward` takes `input`'s shape and returns
    /// the head's outputs. Throws model_error.
    [[nodiscard]] static q_model load(const std::filesystem::path& file, const input_spec& input,
                                      model_head head = model_head::q_values);
    /// A fresh network for `input` (`architecture`: docs/learning.md, "Networks"), seeded; a velocity head ends
    /// in tanh.
    [[nodiscard]] static q_model create(const nlohmann::json& architecture, const input_spec& input, std::uint64_t seed,
                                        model_head head = model_head::q_values);

    q_model(q_model&&) noexcept;
    q_model& operator=(q_model&&) noexcept;
    ~q_model();

    /// Inputs evaluated per forward pass: a swarm's batch is cut into passes of at most this many, so that
    /// what a pass holds (a field model's activations, megabytes per input) does not grow with the swarm.
    static constexpr std::size_t max_pass_inputs = 64;

    /// The outputs of `batch` inputs laid out as `input_spec` says: batch x outputs() floats (Q-values or
    /// velocities), in passes of at most `max_pass_inputs`. Throws model_error when the model's forward fails or
    /// returns any other shape.
    [[nodiscard]] std::vector<float> q_values(std::span<const float> inputs, std::size_t batch) const;
    /// The greedy actions of `batch` inputs (first maximum), as indices into the input's action table.
    [[nodiscard]] std::vector<std::size_t> greedy(std::span<const float> inputs, std::size_t batch) const;
    /// A copy with its own parameters.
    [[nodiscard]] q_model clone() const;
    /// Writes a TorchScript file that `torch.jit.load` (PyTorch) opens.
    void save(const std::filesystem::path& file) const;
    [[nodiscard]] const input_spec& input() const noexcept;
    [[nodiscard]] model_head head() const noexcept;
    /// Outputs per drone: head_outputs(head(), input()).
    [[nodiscard]] std::size_t outputs() const noexcept;
    [[nodiscard]] std::size_t parameter_count() const;
    /// What the model holds while drones fly it: its parameters and, for a loaded model, the peak that a pass
    /// of `max_pass_inputs` inputs added to the process's memory when it was measured at load.
    [[nodiscard]] std::size_t memory_bytes() const;

    struct impl;
    [[nodiscard]] impl& internals() noexcept { return *impl_; }
    [[nodiscard]] const impl& internals() const noexcept { return *impl_; }

private:
    explicit q_model(std::unique_ptr<impl> i);
    std::unique_ptr<impl> impl_;
};

}  // namespace maf::learning
