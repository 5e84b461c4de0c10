quadvio_module(calib
  SOURCES
    src/camera.cpp
    src/triangulation.cpp
    src/rigid_alignment.cpp
    src/epipolar.cpp
    src/dlt.cpp
    src/rig_io.cpp
    src/chessboard.cpp
    src/calibration.cpp
    src/rectify.cpp
    src/report.cpp
  PUBLIC_DEPS quadvio::core Eigen3::Eigen
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d Ceres::ceres)
