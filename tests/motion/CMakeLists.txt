# Tests of headwarp::motion: unit tests on synthetic data, data tests on ../shared/data.
headwarp_add_test(motion_test
  SOURCES templates_test.cpp states_test.cpp npy_test.cpp bvh_test.cpp
  DEPS headwarp::motion
  LABELS unit)
