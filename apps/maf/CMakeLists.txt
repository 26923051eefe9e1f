add_executable(maf main.cpp field_command.cpp bench_command.cpp view_command.cpp plot_command.cpp crazyflie_command.cpp)
target_link_libraries(maf PRIVATE maf_internal CLI11::CLI11 maf_warnings)
target_compile_definitions(maf PRIVATE MAF_VERSION="${PROJECT_VERSION}")
