# maf_viewer: the live web viewer (server, page, encoding) and the WebViewer log handler.
# The page is built into the library (a browser asks for nothing else from disk).
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/page.html
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS page.html embed.cmake
  COMMENT "Embedding the viewer's page")
maf_library(viewer
  SOURCES encoding.cpp server.cpp web_viewer.cpp ${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp
  PUBLIC maf::sdk
  PRIVATE maf::swarm PkgConfig::httplib)
# Generated, and a megabyte of string: compiled on its own (and not checked by clang-tidy).
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/viewer_page.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
