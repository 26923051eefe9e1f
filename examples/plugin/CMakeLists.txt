# An example plugin: a counting agent and its controller, and a drone controller for the built-in drones.
# It builds inside maf's tree and on its own against an installed maf:
#   cmake -S examples/plugin -B build/plugin -DCMAKE_PREFIX_PATH=/where/maf/is/installed
cmake_minimum_required(VERSION 3.25)
if(NOT TARGET maf::sdk)
  project(maf_example_plugin LANGUAGES CXX)
  find_package(maf REQUIRED)
endif()
add_library(maf_example_plugin MODULE counter_plugin.cpp homing_controller.cpp)
target_link_libraries(maf_example_plugin PRIVATE maf::sdk)
if(TARGET maf_warnings)
  target_link_libraries(maf_example_plugin PRIVATE maf_warnings maf_sanitizers)
endif()
