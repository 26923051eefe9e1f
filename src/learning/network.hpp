#pragma once
// libtorch behind q_model: the one header of maf that includes torch (private to maf_learning).

#include <torch/script.h>

#include <initializer_list>
#include <random>
#include <vector>

#include "learning/model.hpp"

namespace maf::learning {

struct q_model::impl {
    torch::jit::Module module;
    input_spec input;
    model_head head = model_head::q_values;
    std::size_t pass_bytes = 0;  ///< measured at load: what a pass of max_pass_inputs inputs adds at its peak

    /// [batch, ...] view of `inputs`, without a copy.
    [[nodiscard]] torch::Tensor view(std::span<const float> inputs, std::size_t batch) const;
    /// forward(x) -> [batch, outputs].
    [[nodiscard]] torch::Tensor forward(const torch::Tensor& x);
    [[nodiscard]] std::vector<torch::Tensor> parameters() const;
};

/// A TorchScript module `name` of one `forward(x)`: an MLP on the flattened x (`in` values) with ReLU hidden
/// layers and `out` outputs, tanh-squashed with `squash`; weights drawn from `rng` as PyTorch initialises them.
[[nodiscard]] torch::jit::Module mlp_module(const std::string& name, std::int64_t in, const std::vector<int>& hidden,
                                            std::int64_t out, bool squash, std::mt19937_64& rng);

/// The parameters of `modules`, one after the other (what an optimiser of them all takes).
[[nodiscard]] std::vector<torch::Tensor> parameters_of(std::initializer_list<const torch::jit::Module*> modules);

/// What a libtorch error says, in one line: its messages carry a C++ backtrace or a TorchScript traceback.
[[nodiscard]] std::string first_line(const std::exception& e);

}  // namespace maf::learning
