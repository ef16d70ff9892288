# Tests of headwarp::gmm.
headwarp_add_test(gmm_test
  SOURCES gmm_test.cpp gmm_json_test.cpp map_adapt_test.cpp
  DEPS headwarp::gmm nlohmann_json::nlohmann_json
  LABELS unit)
