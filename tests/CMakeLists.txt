find_package(GTest REQUIRED)
include(GoogleTest)

add_library(maf_test_support STATIC support/support.cpp)
target_include_directories(maf_test_support PUBLIC support)
target_link_libraries(maf_test_support PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::hiredis maf_warnings)
target_compile_features(maf_test_support PUBLIC cxx_std_20)
target_compile_definitions(maf_test_support PRIVATE
  MAF_TEST_BINARY="$<TARGET_FILE:maf>"
  MAF_TEST_EXAMPLE_PLUGIN="$<TARGET_FILE:maf_example_plugin>"
  MAF_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(maf_test_support maf maf_example_plugin)

# A shared library without maf's entry points, to test the loader's error.
add_library(maf_not_a_plugin MODULE runtime/not_a_plugin.cpp)
# Components that fail, stop the run or hang on purpose.
add_library(maf_test_components MODULE integration/test_components_plugin.cpp)
target_link_libraries(maf_test_components PRIVATE maf_internal maf_warnings)

function(maf_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE maf_internal maf_test_support GTest::gtest_main PkgConfig::hiredis maf_warnings)
  target_compile_definitions(${name} PRIVATE MAF_TEST_NOT_A_PLUGIN="$<TARGET_FILE:maf_not_a_plugin>"
                                              MAF_TEST_COMPONENTS="$<TARGET_FILE:maf_test_components>")
  add_dependencies(${name} maf_not_a_plugin maf_test_components)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180)
endfunction()

# Unit tests of pure code, mirroring src/.
maf_test(runtime_tests runtime/config_test.cpp runtime/experiment_test.cpp runtime/registry_test.cpp
                       runtime/scheduler_test.cpp)
maf_test(comm_tests comm/communicator_conformance_test.cpp comm/state_buffers_test.cpp)
maf_test(sim_tests sim/hello_world_test.cpp sim/spatial_grid_test.cpp)
maf_test(field_tests field/field_test.cpp)
maf_test(control_tests control/keyboard_test.cpp)
maf_test(viewer_tests viewer/encoding_test.cpp)
maf_test(crazyflie_tests crazyflie/crtp_test.cpp crazyflie/client_test.cpp)
# Integration and scenario tests: the real maf binary, real redis-server processes.
maf_test(integration_tests integration/cli_test.cpp integration/hello_world_test.cpp integration/process_test.cpp
                           integration/failure_test.cpp integration/viewer_test.cpp)
target_link_libraries(integration_tests PRIVATE PkgConfig::httplib)
# Scenario tests: small experiments judged by their outcome.
maf_test(scenario_tests scenario/hypotheses_test.cpp scenario/crazyflie_test.cpp)

# One style: the sources as .clang-format lays them out (scripts/setup installs clang-format for tests).
find_program(MAF_CLANG_FORMAT clang-format)
if(MAF_CLANG_FORMAT)
  file(GLOB_RECURSE maf_formatted_sources CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/include/*.hpp ${PROJECT_SOURCE_DIR}/src/*.[ch]pp ${PROJECT_SOURCE_DIR}/apps/*.[ch]pp
       ${PROJECT_SOURCE_DIR}/tests/*.[ch]pp ${PROJECT_SOURCE_DIR}/bench/*.[ch]pp ${PROJECT_SOURCE_DIR}/examples/*.[ch]pp)
  add_test(NAME style.clang_format COMMAND ${MAF_CLANG_FORMAT} --dry-run --Werror ${maf_formatted_sources})
endif()

# The web viewer in a real headless Chromium (Debian's chromium, driven by playwright-core from npm;
# scripts/setup installs both). Screenshots and plots land in test-artefacts/.
find_program(MAF_NODE node REQUIRED)
add_test(NAME browser.viewer
         COMMAND ${MAF_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/viewer_test.mjs --maf $<TARGET_FILE:maf>
                 --source ${PROJECT_SOURCE_DIR} --artefacts ${CMAKE_BINARY_DIR}/test-artefacts)
set_tests_properties(browser.viewer PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)

# Fuzzing (libFuzzer, clang's address and undefined-behaviour sanitizers): the CRTP decoder and the virtual
# Crazyflie's packet handler, 60 s each from a corpus of valid packets (scripts/fuzz).
foreach(target crtp sim)
  add_test(NAME fuzz.${target} COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz ${target} 60 ${CMAKE_BINARY_DIR}/fuzz)
  set_tests_properties(fuzz.${target} PROPERTIES TIMEOUT 300)
endforeach()
