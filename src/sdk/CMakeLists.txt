# maf_sdk: the public headers (include/maf: component model, context, communicator, config reader, registry,
# plugin entry point; include/maf/swarm: the swarm's states, actions and controller interface) and their
# implementation. Plugins link it, and every other library builds on it.
maf_library(sdk EXPORTED
  SOURCES component.cpp config.cpp experiment_document.cpp record_file.cpp registry.cpp status.cpp
  PUBLIC nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog Threads::Threads
  PRIVATE ${CMAKE_DL_LIBS})
target_include_directories(maf_sdk PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                          $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
