#include "learning/classes.hpp"

#include "learning/dqn_controller.hpp"

namespace maf::learning {

void register_classes(registry& r) {
    r.add<dqn_controller>("DQNController", "flies a drone with a TorchScript Q-network (pooled values or fields)");
}

}  // namespace maf::learning
