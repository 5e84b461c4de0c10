# Helpers shared by every module's CMakeLists.txt.

# Warnings as errors on our own code only; third-party headers come in as SYSTEM includes
# through their imported targets.
function(quadvio_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  if(QUADVIO_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                                             -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
    # GCC 12 under -fsanitize=address reports -Wmaybe-uninitialized inside libstdc++'s
    # std::function as used by std::regex (calib/src/chessboard.cpp), a known false positive of
    # the instrumented build: kept as a warning there, not an error.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      target_compile_options(${target} PRIVATE -Wno-error=maybe-uninitialized)
    endif()
    # Eigen stops trusting glibc's malloc alignment when __SANITIZE_ADDRESS__ is defined (gcc)
    # and then allocates with its own offset scheme, while Debian's uninstrumented Ceres frees
    # the same matrices with std::free: ASan "attempting free on address which was not
    # malloc()-ed" in Ceres's covariance SVD (Calibration tests). Keep the two consistent.
    target_compile_definitions(${target} PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
  if(QUADVIO_TSAN)
    target_compile_options(${target} PRIVATE -fsanitize=thread -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=thread)
  endif()
  # libFuzzer build (clang only, scripts/fuzz): coverage instrumentation and ASan + UBSan on our
  # libraries; the fuzz targets themselves link -fsanitize=fuzzer (tests/fuzz/CMakeLists.txt).
  if(QUADVIO_BUILD_FUZZERS)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                             -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# quadvio_module(<name> SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ...)
# Creates the library quadvio_<name>, its alias quadvio::<name>, public headers in
# <name>/include/quadvio/<name>/, and its install and export rules.
function(quadvio_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target quadvio_${name})
  if(ARG_SOURCES)
    add_library(${target} ${ARG_SOURCES})
    set(scope PUBLIC)
  else()
    # Header-only so far (interfaces that later issues implement).
    add_library(${target} INTERFACE)
    set(scope INTERFACE)
  endif()
  add_library(quadvio::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  target_include_directories(${target} ${scope}
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} ${scope} cxx_std_17)
  if(ARG_SOURCES)
    target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    set_target_properties(${target} PROPERTIES OUTPUT_NAME quadvio_${name})
    quadvio_target_defaults(${target})
  else()
    target_link_libraries(${target} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  install(TARGETS ${target} EXPORT quadvioTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()
