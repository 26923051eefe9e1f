# The tests mirror src/: unit tests of pure code per library, integration tests of the real maf binary with
# real redis-server processes, scenario tests that judge small experiments by their outcome, the viewer in a
# real Chromium, fuzzers and the install. Every test carries a label: `ctest -L unit` runs in seconds.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(maf_test_support STATIC support/support.cpp)
target_include_directories(maf_test_support PUBLIC support)
target_link_libraries(maf_test_support PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::hiredis maf_warnings
                                                                                     maf_sanitizers)
target_compile_features(maf_test_support PUBLIC cxx_std_20)
target_compile_definitions(maf_test_support PRIVATE
  MAF_TEST_BINARY="$<TARGET_FILE:maf>"
  MAF_TEST_EXAMPLE_PLUGIN="$<TARGET_FILE:maf_example_plugin>"
  MAF_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(maf_test_support maf maf_example_plugin)

# A shared library without maf's entry points, to test the loader's error.
add_library(maf_not_a_plugin MODULE runtime/not_a_plugin.cpp)
target_link_libraries(maf_not_a_plugin PRIVATE maf_sanitizers)
# Components that fail, stop the run or hang on purpose.
add_library(maf_test_components MODULE integration/test_components_plugin.cpp)
target_link_libraries(maf_test_components PRIVATE maf::sdk maf_warnings maf_sanitizers)

# tests_LABEL: a target that builds what the tests of LABEL need, so that a build that runs only some labels
# (scripts/test: the sanitizer builds, and the ci build in a full run) builds only that.
function(maf_label_needs label)
  if(NOT TARGET tests_${label})
    add_custom_target(tests_${label})
  endif()
  add_dependencies(tests_${label} ${ARGN})
endfunction()

# maf_test(NAME LABELS SOURCES... [LIBS libs...]): a GoogleTest program whose tests carry LABELS (a ;-list).
# The label `sanitizer` marks the concurrency tests (scheduler, communicators, Process workers and failures,
# viewer, Crazyflie scenarios) that CI also runs under ThreadSanitizer (the tsan preset).
# SERIAL: its tests run alone (they judge real-time runs by counts that need an idle machine).
function(maf_test name labels)
  cmake_parse_arguments(arg "SERIAL" "" "LIBS" ${ARGN})
  add_executable(${name} ${arg_UNPARSED_ARGUMENTS})
  # One translation unit per program (MAF_UNITY_BUILD): its files instantiate the same GoogleTest and JSON
  # templates.
  set_target_properties(${name} PROPERTIES UNITY_BUILD ${MAF_UNITY_BUILD} UNITY_BUILD_BATCH_SIZE 0)
  target_link_libraries(${name} PRIVATE ${arg_LIBS} maf::sdk maf_test_support GTest::gtest_main maf_warnings maf_sanitizers)
  target_compile_definitions(${name} PRIVATE MAF_TEST_NOT_A_PLUGIN="$<TARGET_FILE:maf_not_a_plugin>"
                                              MAF_TEST_COMPONENTS="$<TARGET_FILE:maf_test_components>")
  add_dependencies(${name} maf_not_a_plugin maf_test_components)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_tests PROPERTIES TIMEOUT 300)
  # The labels are set when ctest reads the discovered tests: gtest_discover_tests cannot pass a list.
  set(serial "")
  if(arg_SERIAL)
    set(serial " RUN_SERIAL TRUE")
  endif()
  # A program not built (its labels not run by this build) stands as one test NAME_NOT_BUILT: it carries the
  # labels too, so that a run that excludes them excludes it.
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake
       "if(NOT DEFINED ${name}_tests)\n  set(${name}_tests ${name}_NOT_BUILT)\nendif()\n"
       "foreach(t IN LISTS ${name}_tests)\n  set_tests_properties(\"\${t}\" PROPERTIES LABELS \"${labels}\"${serial})\nendforeach()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  foreach(label IN LISTS labels)
    maf_label_needs(${label} ${name})
  endforeach()
endfunction()

# Unit tests, one program per library (the scheduler and the communicators apart: they are concurrent).
maf_test(sdk_tests unit sdk/component_test.cpp sdk/config_test.cpp sdk/experiment_document_test.cpp sdk/record_file_test.cpp sdk/registry_test.cpp LIBS maf_builtins maf::runtime)
maf_test(runtime_tests unit runtime/experiment_test.cpp runtime/lockstep_test.cpp LIBS maf_builtins maf::runtime)
maf_test(scheduler_tests "unit;sanitizer" runtime/scheduler_test.cpp LIBS maf::runtime maf::comm)
# The conformance suite also runs the runtime's staging (cohorts, read caches) on each communicator.
maf_test(comm_tests "unit;sanitizer" comm/communicator_conformance_test.cpp comm/state_buffers_test.cpp
         LIBS maf::comm maf::runtime PkgConfig::hiredis)
maf_test(swarm_tests unit swarm/field_test.cpp swarm/field_3d_test.cpp swarm/spatial_grid_test.cpp swarm/keyboard_test.cpp
                          swarm/controllers_test.cpp swarm/motion_test.cpp swarm/placement_test.cpp swarm/reward_test.cpp
                          swarm/drone_state_test.cpp
         LIBS maf::swarm maf::runtime maf::comm)
maf_test(learning_tests unit learning/model_test.cpp learning/replay_buffer_test.cpp LIBS maf::learning)
# The batch of DQN drones and the replay buffer are private to the library; their tests read the headers where
# they live, which use libtorch.
find_package(Torch REQUIRED)
target_include_directories(learning_tests PRIVATE ${PROJECT_SOURCE_DIR}/src/learning)
target_link_libraries(learning_tests PRIVATE torch)
maf_test(record_tests unit record/npy_test.cpp record/recording_test.cpp record/metrics_test.cpp record/plot_test.cpp record/sweep_test.cpp
         record/compare_test.cpp LIBS maf::record)
maf_test(hello_tests unit hello/hello_world_test.cpp LIBS maf::hello maf_builtins maf::runtime maf::comm)
maf_test(viewer_tests unit viewer/encoding_test.cpp viewer/server_test.cpp LIBS maf::viewer maf::swarm PkgConfig::httplib)
maf_test(crazyflie_tests unit crazyflie/crtp_test.cpp crazyflie/client_test.cpp crazyflie/pilot_test.cpp LIBS maf::crazyflie)
# The radio link against the virtual Crazyradio: the dongle's thread and the drones' threads, under TSan too.
maf_test(radio_tests "unit;sanitizer" crazyflie/radio_test.cpp LIBS maf::crazyflie)
# Integration tests: the real maf binary, real redis-server processes, plugins.
maf_test(cli_tests integration integration/cli_test.cpp integration/plugin_test.cpp integration/records_test.cpp integration/blocks_test.cpp
         integration/python_controller_test.cpp integration/sweep_test.cpp)
maf_test(process_tests "integration;sanitizer" integration/hello_world_test.cpp integration/process_test.cpp
                                               integration/failure_test.cpp integration/viewer_test.cpp
                                               integration/shards_test.cpp
         LIBS PkgConfig::httplib PkgConfig::hiredis)
# maf train, maf eval and DQNController through the binary: in the ci build only (libtorch under AddressSanitizer
# took CI 2 to 3 minutes to build and run; the models' own checks, learning_tests, stay under it).
maf_test(learning_integration_tests learning learning/training_test.cpp learning/actor_test.cpp LIBS maf::learning
         maf::record)
# Hosts on network namespaces of their own (root and `ip netns` needed, else skipped), alone: 1,000 drones.
maf_test(hosts_tests integration integration/hosts_test.cpp SERIAL)
# The readers of records on a run too big to hold in memory (not under the sanitizers, which keep what is freed).
maf_test(big_run_tests scale integration/big_run_test.cpp)
maf_test(perception_parity_tests scale swarm/field_3d_parity_test.cpp LIBS maf::swarm)
# Scenario tests: small experiments judged by their outcome.
maf_test(scenario_tests scenario scenario/hypotheses_test.cpp scenario/determinism_test.cpp)
maf_test(realtime_scenario_tests scenario scenario/realtime_test.cpp SERIAL)
maf_test(crazyflie_scenario_tests "scenario;sanitizer" scenario/crazyflie_test.cpp LIBS PkgConfig::httplib)
maf_test(crazyflie_bench_tests scenario scenario/crazyflie_bench_test.cpp)

# The Python package, tested in Python (pytest, Debian's python3 with numpy and pandas): one test per file.
# Not in sanitizer builds, which do not build the extension.
if(TARGET _maf)
  file(GLOB python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/test_*.py)
  foreach(file IN LISTS python_tests)
    get_filename_component(name ${file} NAME_WE)
    add_test(NAME python.${name} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${file}
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.${name} PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT
      "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MAF_SOURCE_DIR=${PROJECT_SOURCE_DIR};MAF_EXECUTABLE=$<TARGET_FILE:maf>")
  endforeach()
  maf_label_needs(python _maf maf maf_example_plugin)
endif()

# One style: the sources as .clang-format lays them out (scripts/setup installs clang-format for tests).
find_program(MAF_CLANG_FORMAT clang-format)
if(MAF_CLANG_FORMAT)
  file(GLOB_RECURSE maf_formatted_sources CONFIGURE_DEPENDS
       ${PROJECT_SOURCE_DIR}/include/*.hpp ${PROJECT_SOURCE_DIR}/src/*.[ch]pp ${PROJECT_SOURCE_DIR}/apps/*.[ch]pp
       ${PROJECT_SOURCE_DIR}/tests/*.[ch]pp ${PROJECT_SOURCE_DIR}/bench/*.[ch]pp ${PROJECT_SOURCE_DIR}/examples/*.[ch]pp
       ${PROJECT_SOURCE_DIR}/python/*.[ch]pp)
  list(FILTER maf_formatted_sources EXCLUDE REGEX "/node_modules/")
  add_test(NAME style.clang_format COMMAND ${MAF_CLANG_FORMAT} --dry-run --Werror ${maf_formatted_sources})
  set_tests_properties(style.clang_format PROPERTIES LABELS unit)
endif()

# Layering: a target that links the runtime only cannot include a domain header (the build of the first
# fails), and can include the runtime's (the second builds, so the failure is the include's).
foreach(check runtime_includes_swarm runtime_includes_comm runtime_includes_runtime)
  add_executable(layering_${check} EXCLUDE_FROM_ALL layering/${check}.cpp)
  target_link_libraries(layering_${check} PRIVATE maf::runtime)
endforeach()
add_test(NAME layering.runtime_cannot_include_a_domain
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target layering_runtime_includes_swarm)
add_test(NAME layering.runtime_cannot_include_a_communicator
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target layering_runtime_includes_comm)
add_test(NAME layering.runtime_includes_its_own_headers
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target layering_runtime_includes_runtime)
set_tests_properties(layering.runtime_cannot_include_a_domain PROPERTIES LABELS unit RUN_SERIAL TRUE
                     PASS_REGULAR_EXPRESSION "swarm/field.hpp: No such file or directory")
set_tests_properties(layering.runtime_cannot_include_a_communicator PROPERTIES LABELS unit RUN_SERIAL TRUE
                     PASS_REGULAR_EXPRESSION "comm/redis_communicator.hpp: No such file or directory")
set_tests_properties(layering.runtime_includes_its_own_headers PROPERTIES LABELS unit RUN_SERIAL TRUE)

# The install: cmake --install into a prefix, the example plugin built out of tree against it with
# find_package(maf), and an experiment that loads it run by the installed maf.
add_test(NAME install.find_package
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/find_package_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/install-test)
set_tests_properties(install.find_package PROPERTIES LABELS integration TIMEOUT 300)
maf_label_needs(integration maf maf_example_plugin)

# docs/tutorial.md run as a reader would: its files written, its commands run, their output checked.
if(MAF_SANITIZE STREQUAL "")
  add_test(NAME tutorial.runs_as_written
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scenario/tutorial_test.py ${CMAKE_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/tutorial-test)
  set_tests_properties(tutorial.runs_as_written PROPERTIES LABELS scenario TIMEOUT 300)
  maf_label_needs(scenario maf _maf)
endif()

# scripts/setup on a system whose packages it does not know (a bind-mounted /etc/os-release): refused, with
# the list of packages.
add_test(NAME install.setup_refuses_an_unknown_system
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/setup_os_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/setup-os-test)
set_tests_properties(install.setup_refuses_an_unknown_system PROPERTIES LABELS integration TIMEOUT 60)

# The .deb (cpack) unpacked into a scratch root and the /usr/local install, each laid over the machine's in a
# mount namespace of its own: maf, a DQN experiment and `import maf` without PYTHONPATH (needs root).
if(MAF_SANITIZE STREQUAL "")
  add_test(NAME install.package
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/package_test.sh ${CMAKE_BINARY_DIR}
                   ${CMAKE_BINARY_DIR}/package-test)
  set_tests_properties(install.package PROPERTIES LABELS install TIMEOUT 600
                                                  ENVIRONMENT "MAF_VERSION=${PROJECT_VERSION}")
  maf_label_needs(install maf _maf maf_learning maf_python)
endif()

# The web viewer in a real headless Chromium (Debian's chromium, driven by playwright-core from npm;
# scripts/setup installs both). Screenshots and plots land in test-artefacts/.
find_program(MAF_NODE node REQUIRED)
add_test(NAME browser.viewer
         COMMAND ${MAF_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/viewer_test.mjs --maf $<TARGET_FILE:maf>
                 --source ${PROJECT_SOURCE_DIR} --artefacts ${CMAKE_BINARY_DIR}/test-artefacts)
set_tests_properties(browser.viewer PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE LABELS browser)
add_test(NAME browser.viewer_3d
         COMMAND ${MAF_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/viewer_3d_test.mjs --maf $<TARGET_FILE:maf>
                 --source ${PROJECT_SOURCE_DIR} --artefacts ${CMAKE_BINARY_DIR}/test-artefacts)
set_tests_properties(browser.viewer_3d PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE LABELS browser)
maf_label_needs(browser maf)

# Fuzzing (libFuzzer, clang's address and undefined-behaviour sanitizers): the CRTP decoder and the virtual
# Crazyflie's packet handler, 10 s each from a corpus of valid packets (scripts/fuzz; give it longer by hand, as
# `scripts/fuzz sim 600`, after changing either).
foreach(target crtp sim)
  add_test(NAME fuzz.${target} COMMAND ${PROJECT_SOURCE_DIR}/scripts/fuzz ${target} 10 ${CMAKE_BINARY_DIR}/fuzz)
  set_tests_properties(fuzz.${target} PROPERTIES TIMEOUT 300 LABELS fuzz)
endforeach()
