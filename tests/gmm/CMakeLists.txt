# Tests of headwarp::gmm.
headwarp_add_test(gmm_test
  SOURCES gmm_test.cpp map_adapt_test.cpp rng_test.cpp
  DEPS headwarp::gmm
  LABELS unit)
