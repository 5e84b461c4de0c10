configure_file(src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/quadvio/version.hpp @ONLY)

add_executable(quadvio
  src/main.cpp
  src/cmd_dataset_info.cpp
  src/cmd_calibrate.cpp
  src/cmd_sim.cpp
  src/cmd_compare_controllers.cpp
  src/cmd_compare.cpp
  src/compare_report.cpp
  src/cmd_eval.cpp
  src/cmd_run.cpp
  src/dataset_runner.cpp
  src/plot.cpp
  src/closed_loop.cpp
  src/estimator_stack.cpp
  src/config_paths.cpp)
target_include_directories(quadvio PRIVATE src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(quadvio PRIVATE
  QUADVIO_SOURCE_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  QUADVIO_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_FULL_DATADIR}/quadvio/config")
target_link_libraries(quadvio PRIVATE
  quadvio::core quadvio::calib quadvio::frontend quadvio::backend quadvio::control quadvio::sim
  CLI11::CLI11 nlohmann_json::nlohmann_json spdlog::spdlog)
quadvio_target_defaults(quadvio)
install(TARGETS quadvio EXPORT quadvioTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
