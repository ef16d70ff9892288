# Tests of the executables as installed: `cmake --install` into a temporary prefix, then the
# installed headwarp finds its models and scenes and writes itself into the Slurm script.
add_test(NAME cli_install
         COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh" "${PROJECT_BINARY_DIR}"
                 "${CMAKE_CURRENT_BINARY_DIR}/install_work")
set_tests_properties(cli_install PROPERTIES LABELS e2e TIMEOUT 300)

# Tests of the CLI's argument handling (runs the headwarp binary).
headwarp_add_test(cli_args_test
  SOURCES cli_args_test.cpp
  DEPS headwarp::core
  LABELS e2e)
add_dependencies(cli_args_test headwarp)

# Tests of the headwarp CLI as a user runs it: hostile input (docs/reliability.md).
headwarp_add_test(hostile_input_test
  SOURCES hostile_input_test.cpp
  DEPS headwarp::core headwarp::motion headwarp::study
  LABELS e2e
  TIMEOUT 1200)
target_compile_definitions(hostile_input_test PRIVATE HEADWARP_CLI_PATH="$<TARGET_FILE:headwarp>")
add_dependencies(hostile_input_test headwarp)
