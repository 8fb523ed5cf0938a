# ctest driver: install the build tree into a scratch prefix, then configure, build and run the
# consumer project against it with find_package(lhmap).
set(prefix ${BUILD_DIR}/consumer_test/install)
set(consumer_build ${BUILD_DIR}/consumer_test/build)
file(REMOVE_RECURSE ${BUILD_DIR}/consumer_test)
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix}
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
foreach(path bin/lhmap include/lhmap/core/geometry.h lib/cmake/lhmap/lhmapConfig.cmake)
  if(NOT EXISTS ${prefix}/${path})
    message(FATAL_ERROR "install is missing ${path}")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${consumer_build}
                        -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring the consumer failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${consumer_build} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building the consumer failed (${rc})")
endif()
execute_process(COMMAND ${consumer_build}/consumer RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "the consumer failed (${rc})")
endif()
