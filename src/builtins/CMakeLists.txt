# The composition root: registers every library's classes. Front ends (the maf command, the tests) link it;
# the runtime does not, it receives the filled registry. maf_learning and maf_python are opened on first use
# (dlopen), not linked: libtorch's start-up would cost every maf process most of a second, and the Python
# module must not load a second interpreter.
add_library(maf_builtins STATIC builtins.cpp)
set_target_properties(maf_builtins PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(maf_builtins PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/python/include
                                                $<TARGET_PROPERTY:maf_learning,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(maf_builtins PUBLIC maf::sdk ${CMAKE_DL_LIBS}
                                   PRIVATE maf::runtime maf::comm maf::record maf::viewer maf::crazyflie maf::hello
                                           maf_warnings maf_sanitizers)
target_compile_definitions(maf_builtins PRIVATE
  MAF_LEARNING_LIBRARY_BUILT="$<TARGET_FILE:maf_learning>"
  MAF_LEARNING_LIBRARY_NAME="$<TARGET_SONAME_FILE_NAME:maf_learning>"
  MAF_PYTHON_LIBRARY_BUILT="$<TARGET_FILE:maf_python>"
  MAF_PYTHON_LIBRARY_NAME="$<TARGET_SONAME_FILE_NAME:maf_python>"
  MAF_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}"
  MAF_PYTHON_TO_LIBDIR="${MAF_PYTHON_TO_LIBDIR}")
add_dependencies(maf_builtins maf_learning maf_python)
