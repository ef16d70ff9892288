# headwarp::baseline: the frame-wise GMM baseline (paper Eq. 19, after Le et al. 2012):
# training, per-frame box-constrained optimisation, versioned JSON model files.
headwarp_add_library(baseline
  SOURCES framewise.cpp framewise_io.cpp framewise_train.cpp
  PUBLIC_DEPS headwarp::core headwarp::gmm Eigen3::Eigen
  PRIVATE_DEPS headwarp::motion nlohmann_json::nlohmann_json)
