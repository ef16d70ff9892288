# headwarp::gmm: full-covariance Gaussian mixtures (EM, marginal, conditional, sampling, MAP
# adaptation) and their one JSON layout. Pure maths on Eigen; the random numbers are core's.
headwarp_add_library(gmm
  SOURCES gmm.cpp gmm_json.cpp map_adapt.cpp
  PUBLIC_DEPS headwarp::core Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
