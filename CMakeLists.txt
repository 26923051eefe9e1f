cmake_minimum_required(VERSION 3.25)
project(maf VERSION 0.1.0 LANGUAGES CXX DESCRIPTION "Multi-agent framework for collective-intelligence research")

option(MAF_WERROR "Treat compiler warnings as errors" OFF)
option(MAF_BUILD_TESTS "Build the test suite" ON)
option(MAF_BUILD_EXAMPLES "Build the example plugin" ON)
option(MAF_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(MAF_SANITIZE "" CACHE STRING "Build with sanitizers: address (ASan and UBSan) or thread (TSan); empty for none")
set_property(CACHE MAF_SANITIZE PROPERTY STRINGS "" address thread)

set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
include(GNUInstallDirs)
# The Python whose numpy, pandas and pytest maf uses, and for which the `maf` package is built.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python whose numpy, pandas and pytest maf uses")
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter Development.Module Development.Embed)
# Where `cmake --install` puts the `maf` Python package, relative to the prefix: Debian's python3 searches
# lib/python3.X/dist-packages of /usr and of /usr/local, so `import maf` works there without PYTHONPATH.
set(MAF_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "The Python package's folder, below the prefix")
file(RELATIVE_PATH MAF_PYTHON_TO_LIBDIR "/${MAF_PYTHON_INSTALL_DIR}/maf" "/${CMAKE_INSTALL_LIBDIR}")
file(RELATIVE_PATH MAF_PYTHON_TO_BINDIR "/${MAF_PYTHON_INSTALL_DIR}/maf" "/${CMAKE_INSTALL_BINDIR}")

find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(hiredis REQUIRED IMPORTED_TARGET hiredis)
pkg_check_modules(cairo REQUIRED IMPORTED_TARGET cairo)
pkg_check_modules(httplib REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(libusb REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(Threads REQUIRED)
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)  # the hosts' job signatures

include(cmake/maf_targets.cmake)

# The libraries, by layer: the SDK, the runtime, one library per domain (src/); the composition root and the
# command line (apps/); PythonController and the Python module (python/).
add_subdirectory(src)
add_subdirectory(apps)
add_subdirectory(python)
if(MAF_BUILD_EXAMPLES)
  add_subdirectory(examples/plugin)
endif()
if(MAF_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(MAF_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
include(cmake/install.cmake)
