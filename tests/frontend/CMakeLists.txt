quadvio_test(test_frontend
  SOURCES test_detector.cpp test_rigid_alignment.cpp test_stereo_vo.cpp test_stereo_tracker.cpp
          test_robustness.cpp test_landing_pad.cpp test_optical_flow.cpp
          test_frontend_key_policy.cpp
  LIBS quadvio::frontend opencv_imgcodecs opencv_calib3d opencv_features2d)
# The frontend on rendered simulator flights (links sim and control: tests may use everything).
quadvio_test(test_frontend_sim SOURCES test_rendered_sim.cpp test_road_detector.cpp
             LIBS quadvio::frontend quadvio::sim quadvio::control
             LABEL integration)
quadvio_benchmark(bench_frontend SOURCES bench_frontend.cpp LIBS quadvio::frontend)
# The downward camera (issue 17): the landing pad, the optical-flow velocity and the tracker on
# rendered frames of the book's downward camera (links sim: tests may use everything).
quadvio_test(test_down_camera_sim SOURCES test_down_camera_sim.cpp
             LIBS quadvio::frontend quadvio::sim
             LABEL integration)
# The tables of docs/results/pad_flow.md (a measuring tool, not a test).
add_executable(pad_flow_tables pad_flow_tables.cpp)
target_link_libraries(pad_flow_tables PRIVATE quadvio::frontend quadvio::sim)
target_include_directories(pad_flow_tables PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(pad_flow_tables PRIVATE QUADVIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
quadvio_target_defaults(pad_flow_tables)
set_target_properties(pad_flow_tables PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
quadvio_benchmark(bench_down_camera SOURCES bench_down_camera.cpp
                  LIBS quadvio::frontend quadvio::sim)
# The road's frontend on rendered downward frames (issue 19: <= 3 ms per 640 x 480 frame).
quadvio_benchmark(bench_road SOURCES bench_road.cpp LIBS quadvio::frontend quadvio::sim)
