# The composition root: registers every library's classes. Front ends (the maf command, the tests) link it;
# the runtime does not, it receives the filled registry.
add_library(maf_builtins STATIC builtins.cpp)
set_target_properties(maf_builtins PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(maf_builtins PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(maf_builtins PUBLIC maf::sdk
                                   PRIVATE maf::runtime maf::swarm maf::record maf::viewer maf::crazyflie maf::hello maf::learning
                                           maf_warnings maf_sanitizers)
