# libFuzzer targets, one per parser (configure with clang and -DLHMAP_FUZZ=ON; scripts/sanitize.sh
# builds and runs them). Each also becomes a ctest entry that replays its seed corpus and the
# regression inputs once.
set(LHMAP_FUZZ_TARGETS calib poses velodyne config pcd lhmap perturbations)
foreach(name IN LISTS LHMAP_FUZZ_TARGETS)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE lhmap_core lhmap_solver)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  lhmap_target_warnings(fuzz_${name})
  add_test(NAME fuzz_${name}_corpus
           COMMAND fuzz_${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
endforeach()
