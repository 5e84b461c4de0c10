quadvio_test(test_frontend
  SOURCES test_detector.cpp test_rigid_alignment.cpp test_stereo_vo.cpp test_stereo_tracker.cpp
          test_robustness.cpp
  LIBS quadvio::frontend opencv_imgcodecs opencv_calib3d)
# The frontend on rendered simulator flights (links sim and control: tests may use everything).
quadvio_test(test_frontend_sim SOURCES test_rendered_sim.cpp test_road_detector.cpp
             LIBS quadvio::frontend quadvio::sim quadvio::control
             LABEL integration)
quadvio_benchmark(bench_frontend SOURCES bench_frontend.cpp LIBS quadvio::frontend)
