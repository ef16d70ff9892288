# Tests of headwarp::eval.
headwarp_add_test(eval_test
  SOURCES distributions_test.cpp kinematics_test.cpp beats_test.cpp
  DEPS headwarp::eval
  LABELS unit)
headwarp_add_test(eval_systems_test
  SOURCES systems_test.cpp
  DEPS headwarp::eval_systems
  LABELS unit)
# `headwarp evaluate` / `evaluate-motion` / `synth --system framewise` on ../shared/data.
headwarp_add_test(evaluate_cli_test
  SOURCES evaluate_cli_test.cpp
  DEPS headwarp::core
  LABELS data e2e)
