# The build's version in every `quadvio compare` cell (docs/campaigns.md): `git describe` of the
# source tree at configure time, or the project version outside a git checkout.
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE QUADVIO_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE QUADVIO_GIT_DESCRIBE_RC ERROR_QUIET)
if(QUADVIO_GIT_DESCRIBE_RC EQUAL 0 AND NOT QUADVIO_GIT_DESCRIBE STREQUAL "")
  set(QUADVIO_BUILD_VERSION "${PROJECT_VERSION}-${QUADVIO_GIT_DESCRIBE}")
else()
  set(QUADVIO_BUILD_VERSION "${PROJECT_VERSION}")
endif()
configure_file(src/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/quadvio/version.hpp @ONLY)

add_executable(quadvio
  src/main.cpp
  src/cli.cpp
  src/cmd_dataset_info.cpp
  src/cmd_calibrate.cpp
  src/cmd_sim.cpp
  src/cmd_compare_controllers.cpp
  src/cmd_compare.cpp
  src/cmd_compare_merge.cpp
  src/compare_cells.cpp
  src/compare_report.cpp
  src/cmd_eval.cpp
  src/cmd_run.cpp
  src/dataset_runner.cpp
  src/plot.cpp
  src/closed_loop.cpp
  src/closed_loop_outputs.cpp
  src/fault_figures.cpp
  src/estimator_stack.cpp
  src/stack_runner.cpp
  src/evaluation.cpp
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
