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
# What a user reads and runs first: the docs, and the experiments with the shipped model (share/maf/experiments;
# a DQN experiment names its model relative to the working directory, so run it from share/maf).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_SOURCE_DIR}/README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/experiments DESTINATION ${CMAKE_INSTALL_DATADIR}/maf)

# `cpack -G DEB` in a build folder: one .deb of everything above, for /usr (so Debian's python3 finds the package).
set(CPACK_PACKAGE_NAME maf)
set(CPACK_PACKAGE_VENDOR "maf")
set(CPACK_PACKAGE_CONTACT "maf developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)  # Depends from the libraries the binaries link (dpkg-shlibdeps)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS ${PROJECT_BINARY_DIR}/src ${PROJECT_BINARY_DIR}/python)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3, python3-numpy")
include(CPack)
