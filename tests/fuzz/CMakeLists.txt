# libFuzzer targets (QUADVIO_BUILD_FUZZERS=ON, clang only). scripts/fuzz configures build-fuzz with
# clang++-14, builds these and runs each on its seed corpus tests/fuzz/<name>/ (docs/building.md).
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "QUADVIO_BUILD_FUZZERS needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()

# quadvio_fuzzer(<name> LIBS ...): build/fuzz/<name> from <name>.cpp.
function(quadvio_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cpp fuzz_util.hpp)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  quadvio_target_defaults(${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
endfunction()

quadvio_fuzzer(fuzz_asl LIBS quadvio::core)
quadvio_fuzzer(fuzz_config LIBS quadvio::core)
quadvio_fuzzer(fuzz_tum LIBS quadvio::core)
quadvio_fuzzer(fuzz_rig LIBS quadvio::calib)
quadvio_fuzzer(fuzz_png LIBS quadvio::core PNG::PNG)
