#pragma once
// The swarm domain's classes, for the composition root to register.

#include "maf/registry.hpp"

namespace maf::swarm {

/// VirtualDrone2D, FieldModulationEnvironment, HillClimbingController, GoToPointController and
/// KeyboardController.
void register_classes(registry& r);

}  // namespace maf::swarm
