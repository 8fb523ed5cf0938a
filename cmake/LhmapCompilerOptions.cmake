# Compiler settings shared by every lhmap target.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Warnings for our own targets only (third-party headers come in as SYSTEM).
function(lhmap_target_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
endfunction()

# Hardening builds (docs/development.md, "Sanitizers and fuzzing"): AddressSanitizer +
# UndefinedBehaviorSanitizer on everything, and libFuzzer targets for every parser (clang only).
option(LHMAP_SANITIZE "Build with -fsanitize=address,undefined" OFF)
option(LHMAP_FUZZ "Build the libFuzzer targets of tests/fuzz (needs clang)" OFF)
if(LHMAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LHMAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LHMAP_FUZZ needs clang (Debian: clang, libclang-rt-14-dev); configure "
                        "with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  # Every object gets coverage instrumentation; only the fuzz targets link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
