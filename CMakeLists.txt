cmake_minimum_required(VERSION 3.20)
project(quadvio VERSION 0.1.0 LANGUAGES CXX C
        DESCRIPTION "Stereo visual-inertial-ultrasonic estimation and control for quad-rotors")

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(QUADVIO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(QUADVIO_TSAN "Build with ThreadSanitizer (the threaded parts: compare --jobs, sim --render-threads)" OFF)
option(QUADVIO_BUILD_FUZZERS "Build the libFuzzer targets of tests/fuzz (needs clang; scripts/fuzz)" OFF)
option(QUADVIO_BUILD_TESTS "Build the GoogleTest suites" ON)
option(QUADVIO_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(QUADVIO_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder holding the shared EuRoC recordings used by tests and the demo")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(QuadvioHelpers)

# --- Third-party packages: all from Debian 12 (see scripts/setup) ---------------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(PNG REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4.5 REQUIRED COMPONENTS core imgproc imgcodecs calib3d features2d video)
find_package(PkgConfig REQUIRED)
# The float64 Bullet build; its pkg-config file carries -DBT_USE_DOUBLE_PRECISION, which every
# translation unit including a Bullet header must see or memory layouts silently disagree.
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet-float64)
# libdeflate: core's fast PNG path (zlib streams several times faster than zlib's inflate).
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)

# --- Modules: one library each, dependencies as in DESIGN.md ------------------------------
add_subdirectory(core)
add_subdirectory(calib)
add_subdirectory(frontend)
add_subdirectory(backend)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(apps)

if(QUADVIO_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

if(QUADVIO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# --- Install and exported CMake package ---------------------------------------------------
install(EXPORT quadvioTargets
        NAMESPACE quadvio::
        FILE quadvioTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/quadvio)
configure_package_config_file(cmake/quadvioConfig.cmake.in
        ${CMAKE_CURRENT_BINARY_DIR}/quadvioConfig.cmake
        INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/quadvio)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/quadvioConfigVersion.cmake
        VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/quadvioConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/quadvioConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/quadvio)
install(DIRECTORY config/ DESTINATION ${CMAKE_INSTALL_DATADIR}/quadvio/config)
