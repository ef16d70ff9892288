# Tests of headwarp::baseline.
headwarp_add_test(baseline_test
  SOURCES box_minimizer_test.cpp framewise_test.cpp
  DEPS headwarp::baseline
  LABELS unit)
