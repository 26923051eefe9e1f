#pragma once
// The runtime's communicators, for the composition root to register.

#include "maf/registry.hpp"

namespace maf {

/// MemoryCommunicator and RedisCommunicator.
void register_communicators(registry& r);

}  // namespace maf
