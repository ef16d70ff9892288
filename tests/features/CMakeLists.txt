# Tests of headwarp::features. features_test is fast and self-contained (synthetic signals);
# features_data_test scores the default tracker on FDA-UE (../shared/data); features_cli_test
# runs `headwarp features`.
headwarp_add_test(features_test
  SOURCES framing_test.cpp fft_test.cpp contours_test.cpp extract_test.cpp
  DEPS headwarp::features
  LABELS unit)
# The features of a fixed signal against the CSV the code wrote before render-compare
# streamed its audio (byte for byte).
headwarp_add_test(features_golden_test
  SOURCES extract_golden_test.cpp
  DEPS headwarp::features headwarp::media headwarp_media_test_util
  LABELS golden)
headwarp_add_test(features_data_test
  SOURCES features_data_test.cpp
  DEPS headwarp::features
  LABELS data)
headwarp_add_test(features_cli_test
  SOURCES features_cli_test.cpp
  DEPS headwarp::features
  LABELS e2e)
target_compile_definitions(features_cli_test PRIVATE HEADWARP_CLI_PATH="$<TARGET_FILE:headwarp>")
add_dependencies(features_cli_test headwarp)
