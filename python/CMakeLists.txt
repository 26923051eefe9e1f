# The Python side of maf (docs/python.md). PythonController is compiled once and linked twice: into
# maf_python, which the maf command opens on first use and which embeds the interpreter, and into the _maf
# extension, which runs in the interpreter that imported it (Debian's python3 has libpython built in, so
# the extension must not link it).
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

# pybind11's types are hidden, and so must be those that hold them.
add_library(maf_python_controller OBJECT src/python_controller.cpp)
set_target_properties(maf_python_controller PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden)
target_include_directories(maf_python_controller PUBLIC src include)
target_link_libraries(maf_python_controller PUBLIC maf::sdk maf::swarm pybind11::pybind11 fmt::fmt
                                            PRIVATE maf_warnings maf_sanitizers)

# maf_python: PythonController for the maf command, with an embedded interpreter.
add_library(maf_python SHARED src/embedded.cpp)
target_link_libraries(maf_python PRIVATE maf_python_controller pybind11::embed maf_warnings maf_sanitizers)
set_target_properties(maf_python PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                            INSTALL_RPATH "$ORIGIN" CXX_VISIBILITY_PRESET hidden)
install(TARGETS maf_python LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# The `maf` package, laid out in the build tree as Python imports it: PYTHONPATH=build/<preset>/python.
# Not in sanitizer builds: an instrumented extension cannot load into an uninstrumented interpreter.
if(MAF_SANITIZE STREQUAL "")
  pybind11_add_module(_maf MODULE NO_EXTRAS src/module.cpp src/env.cpp)
  target_link_libraries(_maf PRIVATE maf_python_controller maf_builtins maf::runtime maf::swarm maf_warnings)
  target_compile_definitions(_maf PRIVATE MAF_VERSION="${PROJECT_VERSION}" MAF_BUILT_EXECUTABLE="$<TARGET_FILE:maf>"
                                           MAF_PYTHON_TO_BINDIR="${MAF_PYTHON_TO_BINDIR}")
  set_target_properties(_maf PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/maf
                                        INSTALL_RPATH "$ORIGIN/${MAF_PYTHON_TO_LIBDIR}")
  add_dependencies(_maf maf)
  file(GLOB package_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/maf/*.py)
  foreach(f IN LISTS package_files)
    get_filename_component(name ${f} NAME)
    configure_file(${f} ${CMAKE_BINARY_DIR}/python/maf/${name} COPYONLY)
  endforeach()
  install(TARGETS _maf LIBRARY DESTINATION ${MAF_PYTHON_INSTALL_DIR}/maf)
  install(FILES ${package_files} DESTINATION ${MAF_PYTHON_INSTALL_DIR}/maf)
endif()
