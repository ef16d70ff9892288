# headwarp::pipeline: story -> features -> curves per system -> renders -> MP4s (render-compare)
# and single study stimuli. The one module that joins synth/, render/ and media/.
headwarp_add_library(pipeline
  SOURCES render_compare.cpp synthesis.cpp
  PUBLIC_DEPS headwarp::core headwarp::features headwarp::motion
  PRIVATE_DEPS headwarp::media headwarp::model headwarp::baseline headwarp::render
               headwarp::study nlohmann_json::nlohmann_json TBB::tbb)
