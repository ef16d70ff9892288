# render-compare: segment planning (unit) and end to end (e2e: real speech from espeak-ng, the
# committed models and default head, MP4s read back through libavformat).
headwarp_add_test(pipeline_unit_test
  SOURCES render_compare_unit_test.cpp
  DEPS headwarp::pipeline
  LABELS unit)
headwarp_add_test(pipeline_e2e_test
  SOURCES render_compare_test.cpp
  DEPS headwarp::pipeline headwarp::media headwarp::render
  LABELS e2e
  TIMEOUT 900)
add_dependencies(pipeline_e2e_test render-compare)
