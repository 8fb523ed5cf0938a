# lhmap::sim — KITTI-format driving sequences from a procedural city, ray-cast with Embree
# (docs/simulator.md). Only this target links Embree.
add_library(lhmap_sim
  src/sim_options.cc
  src/sim_world.cc
  src/simulator.cc
  src/trajectory.cc
  src/world_builder.cc
)
add_library(lhmap::sim ALIAS lhmap_sim)
set_target_properties(lhmap_sim PROPERTIES EXPORT_NAME sim OUTPUT_NAME lhmap_sim)
target_include_directories(lhmap_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lhmap_sim PUBLIC lhmap_core PRIVATE embree opencv_imgproc opencv_imgcodecs)
lhmap_target_warnings(lhmap_sim)

install(TARGETS lhmap_sim EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
