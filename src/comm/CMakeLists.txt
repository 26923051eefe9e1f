# maf_comm: the communicators, MemoryCommunicator and RedisCommunicator (with its tick barrier and rendezvous).
# The runtime does not link it: it builds communicators by name from the registry the composition root fills,
# and asks them through the SDK's interface for what it needs of a backend (a barrier, a rendezvous).
maf_library(comm
  SOURCES classes.cpp memory_communicator.cpp redis_barrier.cpp redis_communicator.cpp redis_connection.cpp
          redis_rendezvous.cpp redis_states.cpp
  PUBLIC maf::sdk
  PRIVATE PkgConfig::hiredis)
