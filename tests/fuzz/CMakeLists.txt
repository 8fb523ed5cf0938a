# libFuzzer targets, one per parser (configure with clang and -DLHMAP_FUZZ=ON; scripts/sanitize.sh
# builds and runs them). Each also becomes a ctest entry that replays its seed corpus and the
# regression inputs once.
set(LHMAP_FUZZ_TARGETS calib poses velodyne config pcd lhmap perturbations checkpoint_header)
foreach(name IN LISTS LHMAP_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  # Each parser's library alone: core, and for the config target every library with options.
  target_link_libraries(fuzz_${name} PRIVATE lhmap_core)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  lhmap_target_warnings(fuzz_${name})
  add_test(NAME fuzz_${name}_corpus
           COMMAND fuzz_${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
endforeach()
target_link_libraries(fuzz_config PRIVATE lhmap_sim lhmap_mapping lhmap_pipeline)

# The checkpoint reader needs LibTorch: its own target, built from nn's checkpoint code when
# LibTorch is found (the sanitizer tree builds lhmap without lhmap::nn).
find_package(Torch QUIET)
if(Torch_FOUND)
  add_executable(fuzz_checkpoint fuzz_checkpoint.cc
    ${PROJECT_SOURCE_DIR}/nn/src/checkpoint.cc ${PROJECT_SOURCE_DIR}/nn/src/flow_ops.cc
    ${PROJECT_SOURCE_DIR}/nn/src/inference_kernels.cc ${PROJECT_SOURCE_DIR}/nn/src/pose_net.cc
    ${PROJECT_SOURCE_DIR}/nn/src/pose_net_options.cc)
  target_include_directories(fuzz_checkpoint PRIVATE ${PROJECT_SOURCE_DIR}/nn/include)
  target_include_directories(fuzz_checkpoint SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  target_link_libraries(fuzz_checkpoint PRIVATE lhmap_core ${TORCH_LIBRARIES})
  target_link_options(fuzz_checkpoint PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz_checkpoint_corpus
           COMMAND fuzz_checkpoint -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/checkpoint)
  # LibTorch keeps allocations alive at exit: no leak checking for this target.
  set_tests_properties(fuzz_checkpoint_corpus PROPERTIES ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
endif()
