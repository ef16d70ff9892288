# Tests of headwarp::motion: unit tests on synthetic data, data tests on ../shared/data.
headwarp_add_test(motion_test
  SOURCES templates_test.cpp states_test.cpp npy_test.cpp bvh_test.cpp csv_motion_test.cpp
          markers_test.cpp motive_csv_test.cpp motion_io_test.cpp read_options_test.cpp
          motion_level_test.cpp
  DEPS headwarp::motion
  LABELS unit)
headwarp_add_test(motion_data_test
  SOURCES motion_data_test.cpp
  DEPS headwarp::motion
  LABELS data)
headwarp_add_test(motion_cli_test
  SOURCES motion_cli_test.cpp
  DEPS headwarp::motion
  LABELS e2e)
# The CLI's path compiled in: HEADWARP_BIN_DIR does not reach the tests through
# headwarp_add_test's ENVIRONMENT list (only its first entry survives).
target_compile_definitions(motion_cli_test PRIVATE HEADWARP_CLI_PATH="$<TARGET_FILE:headwarp>")
add_dependencies(motion_cli_test headwarp)
# Blender's BVH importer against the exported BVH: runs where blender is installed (CI
# installs it: scripts/install-deps.sh --ci); elsewhere the test skips with a message.
headwarp_add_test(motion_blender_test
  SOURCES blender_import_test.cpp
  DEPS headwarp::motion
  LABELS e2e)
target_compile_definitions(motion_blender_test PRIVATE
  HEADWARP_CLI_PATH="$<TARGET_FILE:headwarp>")
add_dependencies(motion_blender_test headwarp)
