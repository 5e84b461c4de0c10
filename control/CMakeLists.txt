quadvio_module(control
  SOURCES
    src/attitude_kinematics.cpp
    src/flight_controller.cpp
    src/metrics.cpp
    src/mixer.cpp
    src/pd_loops.cpp
    src/position_controller.cpp
    src/position_laws.cpp
    src/road_controller.cpp
  PUBLIC_DEPS quadvio::core Eigen3::Eigen)
