#include "comm/memory_communicator.hpp"
#include "comm/redis_communicator.hpp"
#include "control/controllers.hpp"
#include "crazyflie/cf_drone.hpp"
#include "maf/registry.hpp"
#include "record/loggers.hpp"
#include "sim/hello_world.hpp"
#include "sim/virtual_drone.hpp"
#include "viewer/web_viewer.hpp"

namespace maf {

void register_builtins(registry& r) {
    r.add<memory_communicator>("MemoryCommunicator",
                               "embedded default: threads of one process share states without copies");
    r.add<redis_communicator>("RedisCommunicator",
                              "shares states through a Redis server, across processes and machines");
    hello_world::register_classes(r);
    swarm::register_classes(r);
    control::register_classes(r);
    record::register_classes(r);
    viewer::register_classes(r);
    crazyflie::register_classes(r);
}

}  // namespace maf
