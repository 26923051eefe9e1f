#pragma once
// libtorch behind q_model: the one header of maf that includes torch (private to maf_learning).

#include <torch/script.h>
#include <torch/torch.h>

#include "learning/model.hpp"

namespace maf::learning {

struct q_model::impl {
    torch::jit::Module module;
    input_spec input;
    std::size_t pass_bytes = 0;  ///< measured at load: what a pass of max_pass_inputs inputs adds at its peak

    /// [batch, ...] view of `inputs`, without a copy.
    [[nodiscard]] torch::Tensor view(std::span<const float> inputs, std::size_t batch) const;
    /// forward(x) -> [batch, actions].
    [[nodiscard]] torch::Tensor forward(const torch::Tensor& x);
    [[nodiscard]] std::vector<torch::Tensor> parameters() const;
};

/// What a libtorch error says, in one line: its messages carry a C++ backtrace or a TorchScript traceback.
[[nodiscard]] std::string first_line(const std::exception& e);

}  // namespace maf::learning
