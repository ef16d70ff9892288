# headwarp::eval: objective measures shared by every system (docs/evaluation.md):
# distributions and distances, kinematics on SO(3), beat consistency, diversity.
headwarp_add_library(eval
  SOURCES distributions.cpp kinematics.cpp beats.cpp
  PUBLIC_DEPS headwarp::core)
