# `cmake --install` gives headers, libraries, the CLI and lhmapConfig.cmake, so that another project
# can `find_package(lhmap)` and link lhmap::core (and lhmap::solver).
include(CMakePackageConfigHelpers)
set(LHMAP_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/lhmap)
install(EXPORT lhmapTargets NAMESPACE lhmap:: DESTINATION ${LHMAP_CMAKE_DIR})
configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/lhmapConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/lhmapConfig.cmake INSTALL_DESTINATION ${LHMAP_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/lhmapConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/lhmapConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/lhmapConfigVersion.cmake DESTINATION ${LHMAP_CMAKE_DIR})
