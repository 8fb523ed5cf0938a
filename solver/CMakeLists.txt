# lhmap::solver — Ceres residuals, heat-weighted refinement, edge alignment, covariance,
# relocalization factor.
add_library(lhmap_solver
  src/costs.cc
  src/edge_align.cc
  src/posegraph_demo.cc
  src/refine.cc
  src/relocalization_factor.cc
  src/synthetic.cc
)
add_library(lhmap::solver ALIAS lhmap_solver)
set_target_properties(lhmap_solver PROPERTIES EXPORT_NAME solver OUTPUT_NAME lhmap_solver)
target_include_directories(lhmap_solver PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# The system BLAS ahead of Ceres' ATLAS (cmake/LhmapDependencies.cmake), kept although nothing
# before it calls it (Debian's compilers link --as-needed): one item, so that CMake keeps it whole.
target_link_libraries(lhmap_solver PUBLIC lhmap_core
  "-Wl,--push-state,--no-as-needed,${LHMAP_BLAS_LIBRARY},--pop-state" Ceres::ceres
  PRIVATE opencv_imgproc)
lhmap_target_warnings(lhmap_solver)
# The reduced reprojection cost's kernels take square roots lane by lane; without errno to set
# (nothing here reads it) the compiler vectorizes them (docs/solver.md, "Speed of the refinement").
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/costs.cc PROPERTIES COMPILE_OPTIONS -fno-math-errno)
endif()

install(TARGETS lhmap_solver EXPORT lhmapTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/lhmap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

add_subdirectory(pipeline)
