# maf_viewer: the live web viewer (server, page, encoding) and the WebViewer log handler.
# The page and the scripts it loads are built into the library (a browser asks for nothing else from disk). The
# 3D view draws with three.js, from Debian's libjs-three (r111): its build and its OrbitControls.
find_file(MAF_THREE_JS three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH)
find_file(MAF_THREE_ORBIT_JS OrbitControls.js PATHS /usr/share/javascript/three/examples/js/controls NO_DEFAULT_PATH)
if(NOT MAF_THREE_JS OR NOT MAF_THREE_ORBIT_JS)
  message(FATAL_ERROR "The viewer's 3D view needs three.js: install Debian's libjs-three (scripts/setup does), "
                      "or set MAF_THREE_JS and MAF_THREE_ORBIT_JS to three.min.js and its OrbitControls.js")
endif()
set(embedded)
foreach(item "page.html;page" "${MAF_THREE_JS};three_js" "${MAF_THREE_ORBIT_JS};orbit_controls_js")
  list(GET item 0 input)
  list(GET item 1 function)
  cmake_path(ABSOLUTE_PATH input BASE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set(output ${CMAKE_CURRENT_BINARY_DIR}/viewer_${function}.cpp)
  add_custom_command(
    OUTPUT ${output}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${input} -DOUTPUT=${output} -DFUNCTION=${function}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
    DEPENDS ${input} embed.cmake
    COMMENT "Embedding ${input}")
  list(APPEND embedded ${output})
endforeach()
maf_library(viewer
  SOURCES encoding.cpp server.cpp web_viewer.cpp ${embedded}
  PUBLIC maf::sdk
  PRIVATE maf::swarm PkgConfig::httplib)
# Generated, and megabytes of string: compiled on their own (and not checked by clang-tidy).
set_source_files_properties(${embedded} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
