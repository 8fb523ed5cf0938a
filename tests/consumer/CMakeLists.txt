# A tiny project outside lhmap's tree that uses an installed lhmap through find_package.
cmake_minimum_required(VERSION 3.18)
project(lhmap_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(lhmap 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE lhmap::core lhmap::solver)
