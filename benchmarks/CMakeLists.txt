# Google Benchmark programs and timing apps (never timed unit tests: this machine is shared).
add_executable(refine_vs_pnp refine_vs_pnp.cc)
target_link_libraries(refine_vs_pnp PRIVATE lhmap_solver opencv_calib3d)
lhmap_target_warnings(refine_vs_pnp)

add_executable(refine_residuals_benchmark refine_residuals_benchmark.cc)
target_link_libraries(refine_residuals_benchmark PRIVATE lhmap_solver benchmark::benchmark)
lhmap_target_warnings(refine_residuals_benchmark)

add_executable(edge_align_benchmark edge_align_benchmark.cc)
target_link_libraries(edge_align_benchmark PRIVATE lhmap_solver benchmark::benchmark)
lhmap_target_warnings(edge_align_benchmark)

add_executable(projection_benchmark projection_benchmark.cc)
target_link_libraries(projection_benchmark PRIVATE lhmap_core lhmap_sim benchmark::benchmark)
lhmap_target_warnings(projection_benchmark)

if(LHMAP_WITH_TORCH)
  add_executable(network_benchmark network_benchmark.cc)
  # The system BLAS first, as lhmap_solver links it (cmake/LhmapDependencies.cmake).
  target_link_libraries(network_benchmark PRIVATE
    "-Wl,--push-state,--no-as-needed,${LHMAP_BLAS_LIBRARY},--pop-state" lhmap_nn
    benchmark::benchmark)
  lhmap_target_warnings(network_benchmark)

  add_executable(localizer_long_run localizer_long_run.cc)
  target_link_libraries(localizer_long_run PRIVATE lhmap_pipeline lhmap_nn CLI11::CLI11)
  lhmap_target_warnings(localizer_long_run)
endif()

# Not a timing: how far the edge alignment moves a pose that starts at the truth (docs/real_frames.md).
add_executable(edge_alignment_at_truth edge_alignment_at_truth.cc)
target_link_libraries(edge_alignment_at_truth PRIVATE lhmap_solver CLI11::CLI11 opencv_imgproc)
lhmap_target_warnings(edge_alignment_at_truth)

# Not only a timing: how far the ground step moves a pose that starts at the truth, and its time
# per frame (docs/real_frames.md).
add_executable(ground_at_truth ground_at_truth.cc)
target_link_libraries(ground_at_truth PRIVATE lhmap_pipeline CLI11::CLI11)
lhmap_target_warnings(ground_at_truth)
