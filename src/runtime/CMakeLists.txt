# maf_runtime: the experiment loader, the clocks and scheduler, the root process and Process workers with
# their supervisor, and the communicators (src/comm). It knows no domain: it runs the classes of the
# registry it is given.
maf_library(runtime
  SOURCES child.cpp cohort.cpp common.cpp experiment.cpp hosts.cpp local.cpp lockstep.cpp root.cpp scheduler.cpp status.cpp supervisor.cpp
          ../comm/classes.cpp ../comm/memory_communicator.cpp ../comm/redis_communicator.cpp ../comm/redis_connection.cpp
  PUBLIC maf::sdk
  PRIVATE PkgConfig::hiredis)
target_include_directories(maf_runtime PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src/comm/include>)
