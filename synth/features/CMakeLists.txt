# headwarp::features: framing (the one clock), FFT, openSMILE-style contours, both F0
# trackers, extraction and the feature CSV. Decoding/resampling come from headwarp::media.
headwarp_add_library(features
  SOURCES framing.cpp fft.cpp contours.cpp pitch_acf.cpp pitch_nccf.cpp extract.cpp
          feature_csv.cpp f0_scoring.cpp
  PUBLIC_DEPS headwarp::core
  PRIVATE_DEPS headwarp::media)
