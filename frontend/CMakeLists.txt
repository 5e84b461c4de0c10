quadvio_module(frontend
  SOURCES
    src/detector.cpp
    src/landing_pad.cpp
    src/optical_flow.cpp
    src/rigid_alignment.cpp
    src/road_detector.cpp
    src/stereo_frontend.cpp
    src/stereo_refinement.cpp
    src/stereo_tracker.cpp
    src/stereo_vo.cpp
  PUBLIC_DEPS quadvio::core quadvio::calib opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_video opencv_calib3d)
