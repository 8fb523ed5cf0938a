# Finds every dependency. A missing one stops CMake with the Debian 12 package that provides it;
# scripts/install_deps.sh installs all of them.
macro(lhmap_require found_var name debian_package)
  if(NOT ${found_var})
    message(FATAL_ERROR
      "lhmap: ${name} not found. Install the Debian package '${debian_package}' "
      "(or run scripts/install_deps.sh, which installs every dependency).")
  endif()
endmacro()

find_package(Eigen3 3.3 QUIET NO_MODULE)
lhmap_require(Eigen3_FOUND "Eigen3" "libeigen3-dev")

find_package(Ceres QUIET)
lhmap_require(Ceres_FOUND "Ceres Solver" "libceres-dev")

# The BLAS that serves the whole process. Debian's Ceres links ATLAS's libf77blas, and the first
# library in the link order that defines sgemm_ serves every caller in the process, LibTorch's
# convolutions included. lhmap_solver links the system's libblas.so.3 ahead of Ceres, so that it
# serves them instead: Debian's alternative picks OpenBLAS (libopenblas0-openmp, which shares
# LibTorch's OpenMP threads; scripts/install_deps.sh installs it) or else ATLAS's generic build.
find_library(LHMAP_BLAS_LIBRARY NAMES libblas.so.3 blas)
lhmap_require(LHMAP_BLAS_LIBRARY "BLAS (libblas.so.3)" "libopenblas0-openmp")

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs calib3d)
lhmap_require(OpenCV_FOUND "OpenCV (core imgproc imgcodecs calib3d)"
  "libopencv-dev")

find_package(yaml-cpp QUIET)
lhmap_require(yaml-cpp_FOUND "yaml-cpp" "libyaml-cpp-dev")

find_package(nlohmann_json 3 QUIET)
lhmap_require(nlohmann_json_FOUND "nlohmann-json" "nlohmann-json3-dev")

find_package(CLI11 QUIET)
lhmap_require(CLI11_FOUND "CLI11" "libcli11-dev")

# SuiteSparse backs Ceres' SPARSE_NORMAL_CHOLESKY; check Ceres was built with it.
find_path(LHMAP_CHOLMOD_INCLUDE cholmod.h PATH_SUFFIXES suitesparse)
if(NOT LHMAP_CHOLMOD_INCLUDE)
  set(LHMAP_CHOLMOD_FOUND FALSE)
else()
  set(LHMAP_CHOLMOD_FOUND TRUE)
endif()
lhmap_require(LHMAP_CHOLMOD_FOUND "SuiteSparse (CHOLMOD)" "libsuitesparse-dev")

find_package(FLANN QUIET CONFIG)
if(NOT FLANN_FOUND)
  find_path(LHMAP_FLANN_INCLUDE flann/flann.hpp)
  if(LHMAP_FLANN_INCLUDE)
    set(FLANN_FOUND TRUE)
  endif()
endif()
lhmap_require(FLANN_FOUND "FLANN" "libflann-dev")

find_package(PCL 1.10 QUIET COMPONENTS common io filters kdtree registration)
lhmap_require(PCL_FOUND "PCL (common io filters kdtree registration)" "libpcl-dev")
# Link PCL's libraries by file, not through its imported targets: on Debian 12 those drag in
# VTK's, whose VTK::mpi target needs an MPI that nothing of ours uses.
set(LHMAP_PCL_LIBRARIES)
foreach(lib pcl_common pcl_io pcl_io_ply pcl_filters pcl_kdtree pcl_search pcl_octree
            pcl_registration pcl_features pcl_sample_consensus)
  find_library(LHMAP_${lib}_LIBRARY ${lib})
  lhmap_require(LHMAP_${lib}_LIBRARY "PCL library ${lib}" "libpcl-dev")
  list(APPEND LHMAP_PCL_LIBRARIES ${LHMAP_${lib}_LIBRARY})
endforeach()

find_package(embree 3 QUIET)
lhmap_require(embree_FOUND "Embree 3" "libembree-dev")

# OpenMP runs lhmap's per-point loops (core/parallel.h) on the threads LibTorch's operators use.
# Optional: without it those loops run on one thread.
set(LHMAP_USES_OPENMP OFF)
if(LHMAP_WITH_OPENMP)
  find_package(OpenMP QUIET COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    set(LHMAP_USES_OPENMP ON)
  else()
    message(STATUS "lhmap: OpenMP not found; the per-point loops run on one thread")
  endif()
endif()

if(LHMAP_WITH_TORCH)
  find_package(Torch QUIET)
  lhmap_require(Torch_FOUND "LibTorch" "libtorch-dev")
endif()

if(LHMAP_BUILD_TESTS)
  find_package(GTest QUIET)
  lhmap_require(GTest_FOUND "GoogleTest" "libgtest-dev")
endif()
if(LHMAP_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  lhmap_require(benchmark_FOUND "Google Benchmark" "libbenchmark-dev")
endif()
