# Tests of headwarp::features. features_test is fast and self-contained (synthetic signals);
# features_data_test scores the default tracker on FDA-UE (../shared/data).
headwarp_add_test(features_test
  SOURCES framing_test.cpp fft_test.cpp contours_test.cpp extract_test.cpp
  DEPS headwarp::features
  LABELS unit)
headwarp_add_test(features_data_test
  SOURCES features_data_test.cpp
  DEPS headwarp::features
  LABELS data)
