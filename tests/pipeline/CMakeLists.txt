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

# The MP4s play to the end in headless Chromium (Debian's chromium, playwright-core).
find_program(HEADWARP_CHROMIUM chromium)
find_program(HEADWARP_NODE node)
if(HEADWARP_CHROMIUM AND HEADWARP_NODE)
  add_test(NAME pipeline_browser_playback
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/browser/run_playback_test.sh"
                   "$<TARGET_FILE:render-compare>" "${CMAKE_CURRENT_BINARY_DIR}/playback_work")
  set_tests_properties(pipeline_browser_playback PROPERTIES LABELS e2e TIMEOUT 900)
else()
  message(STATUS "chromium or node not found: the render-compare playback test is not registered")
endif()
