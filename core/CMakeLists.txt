# lhmap::core — geometry, camera, KITTI datasets, maps and their files, projection, configuration,
# the network interface (pose_network.h). Neither a ray tracer nor PCL: the simulator (core/sim,
# lhmap::sim, Embree) and map building (core/mapping, lhmap::mapping, PCL) are targets of their own.
add_library(lhmap_core
  src/camera.cc
  src/checkpoint_file.cc
  src/config.cc
  src/geometry.cc
  src/image_io.cc
  src/io.cc
  src/kitti.cc
  src/lhmap_file.cc
  src/network_input.cc
  src/occlusion_filter.cc
  src/parallel.cc
  src/pcd.cc
  src/perturbation.cc
  src/point_map.cc
  src/progress.cc
  src/projection.cc
  src/sequence_motion.cc
)
add_library(lhmap::core ALIAS lhmap_core)
set_target_properties(lhmap_core PROPERTIES EXPORT_NAME core OUTPUT_NAME lhmap_core)
target_include_directories(lhmap_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lhmap_core
  PUBLIC Eigen3::Eigen opencv_core yaml-cpp
  PRIVATE opencv_imgproc opencv_imgcodecs)
if(LHMAP_USES_OPENMP)
  target_link_libraries(lhmap_core PRIVATE OpenMP::OpenMP_CXX)
endif()
lhmap_target_warnings(lhmap_core)

install(TARGETS lhmap_core EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

add_subdirectory(mapping)
add_subdirectory(sim)
