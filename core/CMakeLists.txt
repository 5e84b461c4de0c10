quadvio_module(core
  SOURCES
    src/asl_dataset.cpp
    src/allocator.cpp
    src/asl_writer.cpp
    src/config.cpp
    src/csv.cpp
    src/geometry.cpp
    src/image_io.cpp
    src/imu_rotation.cpp
    src/png_unfilter.cpp
    src/state.cpp
    src/time.cpp
    src/trajectory_eval.cpp
    src/trajectory_io.cpp
    src/vehicle.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS yaml-cpp PNG::PNG PkgConfig::LIBDEFLATE)
# GCC's -fsplit-paths (on at -O3) turns the Paeth predictor's conditional moves back into branches
# that mispredict on image data: 2.0 against 0.56 ms per 752x480 image (src/png_unfilter.cpp).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/png_unfilter.cpp PROPERTIES COMPILE_OPTIONS -fno-split-paths)
endif()
