include(GoogleTest)

set(QUADVIO_OPENCV_SAMPLES "/usr/share/doc/opencv-doc/examples/data" CACHE PATH
    "OpenCV's sample data (Debian package opencv-doc)")

# quadvio_test(<name> SOURCES ... LIBS ... [LABEL unit|integration|slow]): one GoogleTest binary,
# each test registered with ctest under the label (default unit). unit: a module's code on its
# own, seconds in all (`scripts/test --fast` runs these); integration: the quadvio binary, rendered
# flights, the installed package; slow: Monte Carlo studies (tens of seconds a test).
function(quadvio_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL)
    set(ARG_LABEL unit)
  endif()
  if(NOT ARG_LABEL MATCHES "^(unit|integration|slow)$")
    message(FATAL_ERROR "quadvio_test(${name}): LABEL must be unit, integration or slow")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    QUADVIO_DATA_DIR="${QUADVIO_DATA_DIR}"
    QUADVIO_OPENCV_SAMPLES="${QUADVIO_OPENCV_SAMPLES}"
    QUADVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    QUADVIO_BINARY="$<TARGET_FILE:quadvio>")
  quadvio_target_defaults(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${ARG_LABEL})
endfunction()

# Benchmarks (Google Benchmark): they measure speed and are not part of ctest.
# quadvio_benchmark(<name> SOURCES ... LIBS ...) builds build/bench/<name>.
if(QUADVIO_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
function(quadvio_benchmark name)
  if(NOT QUADVIO_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    QUADVIO_DATA_DIR="${QUADVIO_DATA_DIR}"
    QUADVIO_OPENCV_SAMPLES="${QUADVIO_OPENCV_SAMPLES}"
    QUADVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  quadvio_target_defaults(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
endfunction()

# One folder per module; each CMakeLists.txt there adds that module's suites.
foreach(module core calib frontend backend control sim apps)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()

# The docs name only paths that exist (tests/docs/check_doc_paths.cmake: backticked repository
# paths and relative Markdown links in docs/*.md and docs/results/*.md).
add_test(NAME DocsPaths
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_doc_paths.cmake)
set_tests_properties(DocsPaths PROPERTIES TIMEOUT 60 LABELS unit)

# The exported package: install into a scratch prefix and build a downstream project against it
# (not under sanitizers: the downstream link would need their runtime too).
if(NOT QUADVIO_SANITIZE)
add_test(NAME install_and_find_package
         COMMAND ${CMAKE_COMMAND}
                 -DBINARY_DIR=${CMAKE_BINARY_DIR}
                 -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/downstream
                 -DWORK_DIR=${CMAKE_BINARY_DIR}/downstream_test
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/downstream/run_downstream_test.cmake)
set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 900 LABELS integration)
endif()

