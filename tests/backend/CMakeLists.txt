quadvio_test(test_backend
  SOURCES test_pose_manifold.cpp test_imu_preintegration.cpp test_imu_factor.cpp
          test_range_factor.cpp test_robust_loss.cpp test_bias_and_zero_velocity_factors.cpp
          test_imu_euroc.cpp
          test_propagated_range_factor.cpp test_factor_composition.cpp test_imu_gate.cpp
          test_standstill_and_start_factors.cpp test_window_parts.cpp test_option_key_policy.cpp
  LIBS quadvio::backend quadvio::calib GTest::gmock)
quadvio_benchmark(bench_imu SOURCES bench_imu.cpp LIBS quadvio::backend)
quadvio_test(test_book_filters SOURCES test_book_filters.cpp test_book_filter_models.cpp LIBS quadvio::backend)
quadvio_test(test_pad_estimator SOURCES test_pad_estimator.cpp test_pad_axis_filter.cpp
  LIBS quadvio::backend)
quadvio_test(test_road_estimator SOURCES test_road_estimator.cpp LIBS quadvio::backend)
quadvio_test(test_reprojection_factor SOURCES test_reprojection_factor.cpp LIBS quadvio::backend)
quadvio_test(test_marginalisation_prior SOURCES test_marginalisation_prior.cpp test_schur_complement.cpp
  test_first_estimate_cost_function.cpp LIBS quadvio::backend)
quadvio_test(test_sliding_window SOURCES test_sliding_window.cpp test_sliding_window_gauge.cpp
  test_sliding_window_options.cpp test_sliding_window_euroc.cpp test_sliding_window_anchor.cpp
  LIBS quadvio::backend quadvio::sim quadvio::frontend)
quadvio_test(test_visual_inertial_alignment SOURCES test_visual_inertial_alignment.cpp
  test_alignment_stages.cpp
  LIBS quadvio::backend quadvio::sim)
quadvio_test(test_sliding_window_consistency SOURCES test_sliding_window_consistency.cpp
  LIBS quadvio::backend quadvio::sim
             LABEL slow)
quadvio_benchmark(bench_sliding_window SOURCES bench_sliding_window.cpp LIBS quadvio::backend quadvio::sim)
quadvio_test(test_sliding_window_determinism SOURCES test_sliding_window_determinism.cpp
  LIBS quadvio::backend quadvio::sim Threads::Threads)
