quadvio_module(sim
  SOURCES
    src/physics_world.cpp
    src/renderer.cpp
    src/scene.cpp
    src/texture.cpp
    src/feature_camera.cpp
    src/quadrotor.cpp
    src/replay.cpp
    src/trajectory_spline.cpp
    src/replay_track.cpp
    src/scenario.cpp
    src/sensors.cpp
    src/simulator.cpp
    src/faults.cpp
  PUBLIC_DEPS quadvio::core quadvio::calib
  PRIVATE_DEPS PkgConfig::BULLET opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
