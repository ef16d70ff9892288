# headwarp::gmm: full-covariance Gaussian mixtures (EM, marginal, conditional, sampling) and
# the deterministic Rng. Pure maths on Eigen.
headwarp_add_library(gmm
  SOURCES gmm.cpp map_adapt.cpp rng.cpp
  PUBLIC_DEPS headwarp::core Eigen3::Eigen)
