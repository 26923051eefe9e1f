#include "swarm/classes.hpp"

#include "swarm/controllers.hpp"
#include "swarm/environment.hpp"
#include "swarm/keyboard.hpp"
#include "swarm/virtual_drone.hpp"

namespace maf::swarm {

void register_classes(registry& r) {
    r.add<virtual_drone>("VirtualDrone2D", "simulated 2D drone that perceives the field-modulation map");
    r.add<virtual_drone_3d>("VirtualDrone3D", "simulated 3D drone: an 84^3 field and 27 actions, in an altitude band");
    r.add<field_environment>("FieldModulationEnvironment", "arena walls and rotating points of interest");
    r.add<hill_climbing>("HillClimbingController", "climbs the drone's pooled field; STOP when it is flat");
    r.add<gradient_climbing>("GradientController",
                             "steers along the pooled field's slope, faster where it is steep (continuous actions)");
    r.add<go_to_point>("GoToPointController", "heads for target_position along the axis of the larger distance");
    r.add<keyboard>("KeyboardController", "arrow keys and space in the web viewer drive the agent agent_id");
}

}  // namespace maf::swarm
