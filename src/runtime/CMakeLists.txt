# maf_runtime: the experiment loader, the clocks and scheduler, the root process and Process workers with
# their supervisor, and hosts. It knows no domain and no communicator: it runs the classes of the registry it
# is given.
maf_library(runtime
  SOURCES child.cpp cohort.cpp common.cpp experiment.cpp hosts.cpp launch.cpp liveness.cpp local.cpp lockstep.cpp root.cpp scheduler.cpp
          signing.cpp status.cpp supervisor.cpp watchdog.cpp
  PUBLIC maf::sdk
  PRIVATE OpenSSL::Crypto)
