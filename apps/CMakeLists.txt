# The `lhmap` CLI: thin subcommands over the libraries (it needs lhmap::nn, hence LibTorch).
if(NOT LHMAP_WITH_TORCH)
  return()
endif()
add_executable(lhmap
  main.cc
  cli_common.cc
  cmd_build_map.cc
  cmd_calibrate_ground.cc
  cmd_dataset_info.cc
  cmd_localize.cc
  cmd_make_lhmap.cc
  cmd_overlay.cc
  cmd_posegraph_demo.cc
  cmd_refine_poses.cc
  cmd_simulate.cc
  cmd_train.cc
)
target_compile_definitions(lhmap PRIVATE LHMAP_VERSION="${PROJECT_VERSION}")
target_link_libraries(lhmap PRIVATE lhmap_core lhmap_sim lhmap_mapping lhmap_solver
  lhmap_pipeline lhmap_nn CLI11::CLI11
  nlohmann_json::nlohmann_json opencv_imgcodecs)
lhmap_target_warnings(lhmap)
install(TARGETS lhmap RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
