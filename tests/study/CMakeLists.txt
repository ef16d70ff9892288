# Tests of headwarp::study. unit: plans, statistics, analysis, MP4 checks (self-contained).
# e2e: the worker pool with a fake job that makes real MP4s with the ffmpeg CLI, the CLI
# commands, and the test page in headless Chromium (tests/study/browser).
headwarp_add_test(study_test
  SOURCES study_spec_test.cpp plan_test.cpp stats_test.cpp analysis_test.cpp
  DEPS headwarp::study
  LABELS unit)
