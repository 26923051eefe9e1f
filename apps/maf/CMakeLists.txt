add_executable(maf main.cpp bench_command.cpp crazyflie_command.cpp field_command.cpp learn_command.cpp metrics_command.cpp run_command.cpp sweep_command.cpp
                   plot_command.cpp signals.cpp view_command.cpp)
target_link_libraries(maf PRIVATE maf_builtins maf::runtime maf::swarm maf::record maf::viewer maf::crazyflie
                                  CLI11::CLI11 PkgConfig::hiredis maf_warnings maf_sanitizers)
target_compile_definitions(maf PRIVATE MAF_VERSION="${PROJECT_VERSION}")
set_target_properties(maf PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}" UNITY_BUILD ${MAF_UNITY_BUILD}
                                     UNITY_BUILD_BATCH_SIZE 0)
install(TARGETS maf EXPORT maf-targets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
