# `cmake --install` puts the SDK's headers, the libraries, the maf command and a package config in a
# prefix, so that plugins build against it with find_package(maf) and link maf::sdk.
include(CMakePackageConfigHelpers)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/maf DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT maf-targets NAMESPACE maf:: FILE maf-targets.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/maf)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/mafConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/mafConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/maf)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mafConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mafConfig.cmake ${PROJECT_BINARY_DIR}/mafConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/maf)
