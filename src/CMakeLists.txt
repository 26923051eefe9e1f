# The runtime and built-in classes, as a shared library that the maf command, the tests and plugins link.
add_library(maf_core SHARED
  runtime/builtins.cpp
  runtime/component.cpp
  runtime/config.cpp
  runtime/experiment.cpp
  runtime/registry.cpp
  runtime/runtime.cpp
  runtime/scheduler.cpp
  comm/memory_communicator.cpp
  comm/redis_communicator.cpp
  sim/hello_world.cpp
  field/field.cpp
  sim/swarm.cpp
  sim/virtual_drone.cpp
  control/controllers.cpp
  control/keyboard.cpp
  record/npy.cpp
  record/loggers.cpp
  record/metrics.cpp
  record/recording.cpp
  record/plot.cpp
  record/field_png.cpp
  crazyflie/crtp.cpp
  crazyflie/link.cpp
  crazyflie/radio.cpp
  crazyflie/client.cpp
  crazyflie/cf_drone.cpp
  crazyflie/virtual_crazyflie.cpp
  viewer/encoding.cpp
  viewer/server.cpp
  viewer/web_viewer.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp
)
# The viewer's page is built into the library (a browser asks for nothing else from disk).
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/viewer/page.html
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed.cmake
  DEPENDS viewer/page.html viewer/embed.cmake
  COMMENT "Embedding the viewer's page")
add_library(maf::core ALIAS maf_core)
# The perception kernels are the hot path of every agent step: let the compiler vectorise them fully.
set_source_files_properties(field/field.cpp PROPERTIES COMPILE_OPTIONS "$<$<NOT:$<CONFIG:Debug>>:-O3>")
target_compile_features(maf_core PUBLIC cxx_std_20)
target_include_directories(maf_core
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(maf_core
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog Threads::Threads
  PRIVATE PkgConfig::hiredis PkgConfig::cairo PkgConfig::httplib PkgConfig::libusb ${CMAKE_DL_LIBS} maf_warnings)
set_target_properties(maf_core PROPERTIES OUTPUT_NAME maf VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})

# Internal headers for the command line and the tests (not part of the plugin SDK).
add_library(maf_internal INTERFACE)
target_include_directories(maf_internal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(maf_internal INTERFACE maf_core)
