# lhmap::pipeline — the localizer and the evaluation protocol: the passes over map projection,
# the network (seen only through lhmap/core/pose_network.h, never LibTorch) and the solver.
add_library(lhmap_pipeline
  src/evaluate.cc
  src/figures.cc
  src/forward_search.cc
  src/frames.cc
  src/ground.cc
  src/localizer.cc
  src/localizer_config.cc
  src/report.cc
  src/statistics.cc
)
add_library(lhmap::pipeline ALIAS lhmap_pipeline)
set_target_properties(lhmap_pipeline PROPERTIES EXPORT_NAME pipeline OUTPUT_NAME lhmap_pipeline)
target_include_directories(lhmap_pipeline PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(lhmap_pipeline PUBLIC lhmap_core lhmap_solver
  PRIVATE opencv_imgproc nlohmann_json::nlohmann_json)
lhmap_target_warnings(lhmap_pipeline)

install(TARGETS lhmap_pipeline EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
