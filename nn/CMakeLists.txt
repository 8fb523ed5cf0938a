# lhmap::nn — LibTorch networks. Torch headers are heavy (~20 s, ~1.1 GB per translation unit):
# keep them in few files of this folder.
if(NOT LHMAP_WITH_TORCH)
  return()
endif()
add_library(lhmap_nn
  src/lhmap_net.cc
  src/evaluate.cc
  src/localizer.cc
  src/losses.cc
  src/make_lhmap.cc
  src/pose_net.cc
  src/runtime.cc
  src/train.cc
  src/training_data.cc
)
add_library(lhmap::nn ALIAS lhmap_nn)
# The fused inference kernels' loops vectorise only when the compiler may assume that float
# operations do not trap (they never test the FP exception flags): their selects stay branches
# otherwise. It changes no result.
set_source_files_properties(src/pose_net.cc PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
set_target_properties(lhmap_nn PROPERTIES EXPORT_NAME nn OUTPUT_NAME lhmap_nn)
target_include_directories(lhmap_nn PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# pose_net.h exposes LibTorch types: consumers of lhmap::nn compile against LibTorch too.
target_link_libraries(lhmap_nn PUBLIC lhmap_core lhmap_solver ${TORCH_LIBRARIES})
target_include_directories(lhmap_nn SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
lhmap_target_warnings(lhmap_nn)
install(TARGETS lhmap_nn EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
