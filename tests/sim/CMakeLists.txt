quadvio_test(test_sim SOURCES test_physics_world.cpp test_simulator.cpp test_scenario.cpp test_feature_camera.cpp test_replay.cpp test_render_vs_bullet.cpp
                              test_controllers_in_bullet.cpp test_scenario_flights.cpp test_motors.cpp
             LIBS quadvio::sim quadvio::control)
quadvio_test(test_sim_render SOURCES test_scene.cpp test_renderer.cpp
             LIBS quadvio::sim opencv_core opencv_imgproc opencv_calib3d)
quadvio_benchmark(bench_renderer SOURCES bench_renderer.cpp LIBS quadvio::sim)
quadvio_benchmark(bench_feature_camera SOURCES bench_feature_camera.cpp LIBS quadvio::sim)
quadvio_benchmark(bench_motors SOURCES bench_motors.cpp LIBS quadvio::sim)
# Sensor faults (issue 18).
quadvio_test(test_sim_faults SOURCES test_faults.cpp LIBS quadvio::sim)
