# Tests of headwarp::study. unit: plans, statistics, analysis, MP4 checks (self-contained).
# e2e: the worker pool with a fake job that makes real MP4s with the ffmpeg CLI, the CLI
# commands, and the test page in headless Chromium (tests/study/browser).
headwarp_add_test(study_test
  SOURCES study_spec_test.cpp plan_test.cpp stats_test.cpp analysis_test.cpp
  DEPS headwarp::study
  LABELS unit)
headwarp_add_test(study_render_test
  SOURCES render_jobs_test.cpp
  DEPS headwarp::study
  LABELS e2e)
# The test page in headless Chromium (playwright-core from npm, Debian's /usr/bin/chromium).
find_program(HEADWARP_CHROMIUM chromium)
find_program(HEADWARP_NODE node)
if(HEADWARP_CHROMIUM AND HEADWARP_NODE)
  add_test(NAME study_page_browser
           COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/browser/run_page_test.sh"
                   "$<TARGET_FILE:headwarp>" "${CMAKE_CURRENT_BINARY_DIR}/page_test_work")
  set_tests_properties(study_page_browser PROPERTIES LABELS e2e TIMEOUT 600
                       ENVIRONMENT "HEADWARP_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
else()
  message(STATUS "chromium or node not found: the study page browser test is not registered")
endif()
headwarp_add_test(study_cli_test
  SOURCES study_cli_test.cpp
  DEPS headwarp::core headwarp::motion nlohmann_json::nlohmann_json
  LABELS e2e)
add_dependencies(study_cli_test headwarp)
# A study rendered on a real Slurm cluster (scripts/slurm-local.sh start; .ci/run starts it):
# skips (77) when none answers.
add_test(NAME study_slurm_e2e
         COMMAND bash "${CMAKE_CURRENT_SOURCE_DIR}/slurm_e2e_test.sh" "$<TARGET_FILE:headwarp>"
                 "${CMAKE_CURRENT_BINARY_DIR}/slurm_work")
set_tests_properties(study_slurm_e2e PROPERTIES LABELS "slurm;e2e" TIMEOUT 1200
                     SKIP_RETURN_CODE 77)
