# Tests of headwarp::eval.
headwarp_add_test(eval_test
  SOURCES distributions_test.cpp kinematics_test.cpp beats_test.cpp
  DEPS headwarp::eval
  LABELS unit)
