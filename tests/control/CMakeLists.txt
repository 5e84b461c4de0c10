quadvio_test(test_control
  SOURCES test_mixer.cpp test_stability.cpp test_laws.cpp test_config.cpp test_road_laws.cpp
    test_flight_controller.cpp test_metrics.cpp test_closed_loop.cpp
  LIBS quadvio::control)
