# Runs the quadvio binary itself.
quadvio_test(test_apps SOURCES test_cli.cpp test_sim_cli.cpp test_compare_cli.cpp test_run_eval.cpp
             test_pad_loop.cpp test_faults_cli.cpp test_road_loop.cpp
             LIBS quadvio::core nlohmann_json::nlohmann_json
             LABEL integration)
add_dependencies(test_apps quadvio)
