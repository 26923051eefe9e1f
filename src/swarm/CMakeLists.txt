# maf_swarm: the field-modulation swarm: perception, VirtualDrone2D, the environment, placement, and the
# hill-climbing, go-to-point and keyboard controllers.
maf_library(swarm
  SOURCES classes.cpp controllers.cpp environment.cpp field.cpp field_3d.cpp keyboard.cpp motion.cpp placement.cpp readers.cpp reward.cpp senses.cpp
          session.cpp virtual_drone.cpp
  PUBLIC maf::sdk)
# The perception kernels are the hot path of every agent step: let the compiler vectorise them fully, and
# align their functions and loops so that their speed does not depend on where the linker places them (5.4
# against 5.0 us for the full step, with the same code, when the libraries were split).
set_source_files_properties(field.cpp field_3d.cpp PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3;-falign-functions=64;-falign-loops=32>"
                                                SKIP_UNITY_BUILD_INCLUSION ON)
# target_clones dispatches before ThreadSanitizer starts, which crashes every TSan binary at load.
if(MAF_SANITIZE STREQUAL "thread")
  set_source_files_properties(field.cpp PROPERTIES COMPILE_DEFINITIONS MAF_NO_TARGET_CLONES)
endif()
