# lhmap::mapping — the global LiDAR map of a KITTI-format sequence (docs/maps.md). Only this
# target includes PCL.
add_library(lhmap_mapping
  src/deskew.cc
  src/map_build.cc
  src/refine_poses.cc
)
add_library(lhmap::mapping ALIAS lhmap_mapping)
set_target_properties(lhmap_mapping PROPERTIES EXPORT_NAME mapping OUTPUT_NAME lhmap_mapping)
target_include_directories(lhmap_mapping PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lhmap_mapping PUBLIC lhmap_core PRIVATE ${LHMAP_PCL_LIBRARIES})
target_include_directories(lhmap_mapping SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(lhmap_mapping PRIVATE ${PCL_DEFINITIONS})
lhmap_target_warnings(lhmap_mapping)
# GCC 12 reports -Warray-bounds inside Eigen's SSE loads where PCL's registration instantiates
# Eigen::umeyama (third-party code, a known false positive); our own code has none.
set_source_files_properties(src/refine_poses.cc PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)

install(TARGETS lhmap_mapping EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
