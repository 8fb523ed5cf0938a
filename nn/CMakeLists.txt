# lhmap::nn — LibTorch networks (PoseNet, the LHMap network), losses, training, checkpoints, and
# PoseNet behind the plain-data network interface (torch_pose_network.h). Torch headers are heavy
# (~20 s, ~1.1 GB per translation unit): keep them in few files of this folder. It links core and
# mapping (training builds maps), never the solver or the pipeline.
if(NOT LHMAP_WITH_TORCH)
  return()
endif()
set(LHMAP_POSENET_SOURCES
  src/checkpoint.cc
  src/flow_ops.cc
  src/inference_kernels.cc
  src/pose_net.cc
  src/pose_net_options.cc
)
add_library(lhmap_nn
  ${LHMAP_POSENET_SOURCES}
  src/lhmap_net.cc
  src/losses.cc
  src/make_lhmap.cc
  src/runtime.cc
  src/torch_pose_network.cc
  src/train.cc
  src/training_data.cc
)
add_library(lhmap::nn ALIAS lhmap_nn)
# The fused inference kernels' loops vectorise only when the compiler may assume that float
# operations do not trap (they never test the FP exception flags): their selects stay branches
# otherwise. It changes no result. Kept on every file that was once pose_net.cc. -ffp-contract=off:
# their vector clones (core/vector_clones.h) compute the baseline's floats, with no fused
# multiply-add (the baseline x86-64 target has none, so this changes no result either).
list(TRANSFORM LHMAP_POSENET_SOURCES PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
set_source_files_properties(${LHMAP_POSENET_SOURCES} PROPERTIES COMPILE_OPTIONS
  "-fno-trapping-math;-ffp-contract=off")
set_target_properties(lhmap_nn PROPERTIES EXPORT_NAME nn OUTPUT_NAME lhmap_nn)
target_include_directories(lhmap_nn PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# pose_net.h exposes LibTorch types: consumers of lhmap::nn compile against LibTorch too.
# A program that links Ceres gets the system BLAS ahead of Ceres' ATLAS through lhmap_solver
# (cmake/LhmapDependencies.cmake). The item is not repeated here: a second owner would let CMake
# move it behind Ceres on the link line, and ATLAS would then serve LibTorch.
target_link_libraries(lhmap_nn PUBLIC lhmap_core lhmap_mapping ${TORCH_LIBRARIES}
  PRIVATE opencv_imgproc)
target_include_directories(lhmap_nn SYSTEM PUBLIC ${TORCH_INCLUDE_DIRS})
lhmap_target_warnings(lhmap_nn)
install(TARGETS lhmap_nn EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
