quadvio_test(test_calib
  SOURCES test_camera.cpp test_triangulation.cpp test_epipolar.cpp test_dlt.cpp test_rig_io.cpp
          test_rectify.cpp test_calibration.cpp test_opencv_compare.cpp
          test_book_corners.cpp
  LIBS quadvio::calib opencv_core opencv_imgproc opencv_calib3d)
# Runs the quadvio binary (`quadvio calibrate`); separate so that test_calib needs only calib.
quadvio_test(test_calibrate_cli
  SOURCES test_calibrate_cli.cpp
  LIBS quadvio::calib opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json
             LABEL integration)
add_dependencies(test_calibrate_cli quadvio)
