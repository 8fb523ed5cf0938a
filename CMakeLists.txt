cmake_minimum_required(VERSION 3.18)
project(lhmap VERSION 0.1.0 LANGUAGES CXX)

option(LHMAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LHMAP_BUILD_BENCHMARKS "Build the Google Benchmark programs and timing apps" ON)
option(LHMAP_WITH_TORCH "Build lhmap::nn against LibTorch (libtorch-dev)" ON)
option(LHMAP_WITH_OPENMP "Run lhmap's per-point loops on OpenMP's threads (LibTorch's)" ON)

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(LhmapCompilerOptions)
include(LhmapDependencies)
include(GNUInstallDirs)

add_subdirectory(core)
add_subdirectory(solver)
add_subdirectory(nn)
add_subdirectory(apps)

if(LHMAP_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(LHMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(LhmapInstall)
