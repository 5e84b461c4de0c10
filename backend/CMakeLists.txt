# Factors, IMU preintegration and the sliding-window estimator (issue 6).
quadvio_module(backend
  SOURCES
    src/pose_manifold.cpp
    src/imu_preintegration.cpp
    src/factors/imu_factor.cpp
    src/factors/bias_random_walk_factor.cpp
    src/factors/robust_loss.cpp
    src/factors/range_factor.cpp
    src/factors/propagated_range_factor.cpp
    src/factors/zero_velocity_factor.cpp
    src/factors/no_motion_factor.cpp
    src/factors/static_gravity_factor.cpp
    src/factors/reprojection_factor.cpp
    src/schur_complement.cpp
    src/factors/marginalisation_prior.cpp
    src/factors/first_estimate_cost_function.cpp
    src/sliding_window.cpp
    src/sliding_window_problem.cpp
    src/sliding_window_marginalisation.cpp
    src/sliding_window_update.cpp
    src/window/imu_buffer.cpp
    src/window/rest_tests.cpp
    src/window/standstill_detector.cpp
    src/window/initialiser.cpp
    src/sliding_window_options.cpp
    src/sliding_window_health.cpp
    src/imu_gate.cpp
    src/visual_inertial_alignment.cpp
    src/alignment/stereo_span.cpp
    src/alignment/inertial_alignment.cpp
    # The book's three filters (§7.2, issue 8).
    src/filters/book_filter_inputs.cpp
    src/filters/range_height_gate.cpp
    src/filters/kalman_filter.cpp
    src/filters/luenberger_observer.cpp
    src/filters/complementary_filter.cpp
    src/filters/book_filters.cpp
    # The landing-pad estimator of chapter 6 (§6.1, issue 17).
    src/pad/pad_estimator.cpp
    src/pad/pad_estimator_options.cpp
    src/pad/pad_axis_filter.cpp
    # The road estimator of chapter 6 (§6.3, issue 19).
    src/road/road_estimator.cpp
  PUBLIC_DEPS quadvio::core quadvio::calib Ceres::ceres)
