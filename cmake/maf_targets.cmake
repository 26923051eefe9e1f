# Settings every maf target shares, carried by targets rather than directories.

# Warnings (and -Werror in CI builds).
add_library(maf_warnings INTERFACE)
target_compile_options(maf_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
                                              $<$<BOOL:${MAF_WERROR}>:-Werror>)

# Sanitizers (the asan and tsan presets). Every target of the build links this, so that the maf command,
# its libraries, the tests and the plugins they load are all instrumented.
add_library(maf_sanitizers INTERFACE)
if(MAF_SANITIZE STREQUAL "address")
  # GCC's -Wmaybe-uninitialized gives false positives in instrumented code (std::regex here); the plain
  # builds keep the warning.
  target_compile_options(maf_sanitizers INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=undefined
                                                  -fno-omit-frame-pointer -Wno-maybe-uninitialized)
  target_link_options(maf_sanitizers INTERFACE -fsanitize=address,undefined)
elseif(MAF_SANITIZE STREQUAL "thread")
  target_compile_options(maf_sanitizers INTERFACE -fsanitize=thread -fno-omit-frame-pointer -Wno-maybe-uninitialized)
  target_link_options(maf_sanitizers INTERFACE -fsanitize=thread)
elseif(NOT MAF_SANITIZE STREQUAL "")
  message(FATAL_ERROR "MAF_SANITIZE must be address, thread or empty, not ${MAF_SANITIZE}")
endif()

option(MAF_UNITY_BUILD "Compile each library and test program as one translation unit (faster clean builds)" ON)

# maf_library(NAME [EXPORTED] SOURCES ... [PUBLIC deps] [PRIVATE deps])
# A shared library of maf: C++20, the warnings, and the include directory `include/` beside its sources as
# its interface. Only what a target links can be included, so a layer cannot reach a library it does not
# depend on. Every library is installed (the maf command needs them); only an EXPORTED one, whose headers are
# installed too, is a target of the installed package (the SDK).
function(maf_library name)
  cmake_parse_arguments(arg "EXPORTED" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(maf_${name} SHARED ${arg_SOURCES})
  add_library(maf::${name} ALIAS maf_${name})
  target_compile_features(maf_${name} PUBLIC cxx_std_20)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_include_directories(maf_${name} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  endif()
  target_link_libraries(maf_${name} PUBLIC ${arg_PUBLIC} PRIVATE ${arg_PRIVATE} maf_warnings maf_sanitizers)
  # One translation unit per library (MAF_UNITY_BUILD): its sources instantiate the same JSON, fmt and spdlog
  # templates, which took most of each file's compile.
  set_target_properties(maf_${name} PROPERTIES EXPORT_NAME ${name} VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                                               INSTALL_RPATH "$ORIGIN" UNITY_BUILD ${MAF_UNITY_BUILD}
                                               UNITY_BUILD_BATCH_SIZE 0)
  if(arg_EXPORTED)
    install(TARGETS maf_${name} EXPORT maf-targets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  else()
    install(TARGETS maf_${name} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  endif()
endfunction()
