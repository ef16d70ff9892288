# headwarp::eval: objective measures shared by every system (docs/evaluation.md):
# distributions and distances, kinematics on SO(3), beat consistency, diversity.
headwarp_add_library(eval
  SOURCES distributions.cpp kinematics.cpp beats.cpp plot_script.cpp
  PUBLIC_DEPS headwarp::core)
target_compile_definitions(headwarp_eval PRIVATE
  HEADWARP_EVAL_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_kinematics.py")

# headwarp::eval_systems: every system side by side (natural, template, frame-wise baselines),
# leave-one-clip-out on a corpus (synth/eval/systems.h). Separate from headwarp::eval, which
# headwarp::model itself uses.
headwarp_add_library(eval_systems
  SOURCES systems.cpp
  PUBLIC_DEPS headwarp::eval headwarp::model headwarp::baseline headwarp::features
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
