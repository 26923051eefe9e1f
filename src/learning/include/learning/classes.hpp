#pragma once
// The classes of maf_learning, for the composition root.

#include "maf/registry.hpp"

namespace maf::learning {

/// Registers DQNController.
void register_classes(registry& r);

}  // namespace maf::learning
