quadvio_test(test_core
  SOURCES test_time.cpp test_geometry.cpp test_config.cpp test_asl_dataset.cpp
          test_trajectory_io.cpp test_image_io.cpp test_vehicle.cpp
          test_asl_writer.cpp test_trajectory_eval.cpp test_allocator.cpp
          test_fuzz_regressions.cpp test_imu_rotation.cpp
  LIBS quadvio::core)
quadvio_benchmark(bench_image_io SOURCES bench_image_io.cpp LIBS quadvio::core)
