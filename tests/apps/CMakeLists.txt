# Runs the quadvio binary itself.
quadvio_test(test_apps SOURCES test_cli.cpp test_sim_cli.cpp test_compare_cli.cpp test_run_eval.cpp
             test_pad_loop.cpp test_faults_cli.cpp test_road_loop.cpp
             LIBS quadvio::core nlohmann_json::nlohmann_json
             LABEL integration)
add_dependencies(test_apps quadvio)

# The commands' evaluation and output layer, compiled in (the binary's internals are not a library).
quadvio_test(test_evaluation SOURCES test_evaluation.cpp ${PROJECT_SOURCE_DIR}/apps/src/evaluation.cpp
             LIBS quadvio::core quadvio::calib quadvio::frontend quadvio::control quadvio::sim
                  nlohmann_json::nlohmann_json)
target_include_directories(test_evaluation PRIVATE ${PROJECT_SOURCE_DIR}/apps/src)
