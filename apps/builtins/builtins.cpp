#include "builtins.hpp"

#include "comm/classes.hpp"
#include "crazyflie/cf_drone.hpp"
#include "hello/hello_world.hpp"
#include "learning/classes.hpp"
#include "record/loggers.hpp"
#include "swarm/classes.hpp"
#include "viewer/web_viewer.hpp"

namespace maf {

void register_builtins(registry& r) {
    register_communicators(r);
    hello_world::register_classes(r);
    swarm::register_classes(r);
    record::register_classes(r);
    viewer::register_classes(r);
    crazyflie::register_classes(r);
    learning::register_classes(r);
}

}  // namespace maf
