#include "comm/classes.hpp"

#include "comm/memory_communicator.hpp"
#include "comm/redis_communicator.hpp"

namespace maf {

void register_communicators(registry& r) {
    r.add<memory_communicator>("MemoryCommunicator",
                               "embedded default: threads of one process share states without copies");
    r.add<redis_communicator>("RedisCommunicator",
                              "shares states through a Redis server, across processes and machines");
}

}  // namespace maf
