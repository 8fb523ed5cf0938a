# GoogleTest suites, one binary per library (torch tests in their own binary: each torch process
# costs ~1 s to start), plus the install/find_package consumer check.
include(GoogleTest)

add_library(lhmap_test_util STATIC test_util.cc)
target_include_directories(lhmap_test_util PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(lhmap_test_util PUBLIC LHMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(lhmap_test_util PUBLIC lhmap_core lhmap_sim lhmap_solver GTest::gtest
  opencv_imgcodecs)

function(lhmap_add_test_binary name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE lhmap_test_util GTest::gtest_main)
  lhmap_target_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

lhmap_add_test_binary(core_tests
  core/camera_test.cc
  core/checkpoint_file_test.cc
  core/config_test.cc
  core/geometry_test.cc
  core/io_test.cc
  core/kitti_test.cc
  core/lhmap_file_test.cc
  core/map_test.cc
  core/parallel_test.cc
  core/perturbation_test.cc
  core/progress_test.cc
  core/random_test.cc
  core/sequence_motion_test.cc
  core/simulator_test.cc
)
target_link_libraries(core_tests PRIVATE lhmap_mapping opencv_imgproc)

lhmap_add_test_binary(solver_tests
  solver/edge_align_test.cc
  solver/refine_test.cc
  solver/reprojection_normal_cost_test.cc
  solver/residuals_test.cc
)
target_link_libraries(solver_tests PRIVATE opencv_imgproc)

# Pose refinement: GICP and NDT over simulated scans take ~30 s each here and ~7 min under ASan
# (PCL's registration templates are instantiated, and instrumented, in our translation unit), so
# the sanitizer tree runs only its error checks.
add_executable(mapping_tests mapping/deskew_test.cc mapping/refine_poses_test.cc)
target_link_libraries(mapping_tests PRIVATE lhmap_test_util lhmap_mapping GTest::gtest_main)
lhmap_target_warnings(mapping_tests)
if(LHMAP_SANITIZE)
  gtest_discover_tests(mapping_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "*BadInput*")
else()
  gtest_discover_tests(mapping_tests DISCOVERY_TIMEOUT 60)
endif()

# The pipeline's rules with a scripted network: no LibTorch, so the sanitizer tree runs them too.
lhmap_add_test_binary(pipeline_tests
  pipeline/evaluate_test.cc
  pipeline/fake_network.cc
  pipeline/forward_search_test.cc
  pipeline/ground_test.cc
  pipeline/localizer_rules_test.cc
)
target_link_libraries(pipeline_tests PRIVATE lhmap_pipeline opencv_imgproc opencv_imgcodecs)

if(LHMAP_WITH_TORCH)
  lhmap_add_test_binary(cli_tests apps/cli_test.cc)
  target_link_libraries(cli_tests PRIVATE lhmap_pipeline nlohmann_json::nlohmann_json)
  target_compile_definitions(cli_tests PRIVATE LHMAP_CLI_PATH="$<TARGET_FILE:lhmap>")
  add_dependencies(cli_tests lhmap)

  # One ctest entry for the whole binary: each torch process costs ~1 s to start.
  add_executable(nn_tests nn/lhmap_net_test.cc nn/localizer_test.cc nn/make_lhmap_test.cc
                          nn/pose_net_test.cc nn/runtime_test.cc nn/training_test.cc)
  target_link_libraries(nn_tests PRIVATE lhmap_test_util lhmap_nn lhmap_pipeline lhmap_mapping
                                         GTest::gtest_main
                                         nlohmann_json::nlohmann_json opencv_imgproc)
  lhmap_target_warnings(nn_tests)
  add_test(NAME nn_tests COMMAND nn_tests)
  set_tests_properties(nn_tests PROPERTIES TIMEOUT 600)
endif()

if(LHMAP_FUZZ)
  add_subdirectory(fuzz)
endif()

if(LHMAP_SANITIZE OR LHMAP_FUZZ)
  return()  # the install check needs neither
endif()
add_test(NAME install_and_find_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 300)

# scripts/compare_runs.sh (an analysis script in python3, which PCL's VTK pulls in on Debian).
find_program(LHMAP_PYTHON3 python3)
if(LHMAP_PYTHON3)
  add_test(NAME compare_runs_script
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/compare_runs_test.sh
                   ${PROJECT_SOURCE_DIR}/scripts/compare_runs.sh)
else()
  message(STATUS "no python3: the compare_runs_script test is left out")
endif()
