# Tests of headwarp::media. Fixtures are made by the tests (WAV bytes written directly, other
# formats with the ffmpeg CLI, which scripts/install-deps.sh installs).
add_library(headwarp_media_test_util STATIC media_test_util.cpp)
target_link_libraries(headwarp_media_test_util PUBLIC headwarp::test_support GTest::gtest)
headwarp_set_warnings(headwarp_media_test_util)

headwarp_add_test(media_test
  SOURCES audio_test.cpp audio_reader_test.cpp mp4_writer_test.cpp
  DEPS headwarp::media headwarp_media_test_util
  LABELS unit)

headwarp_add_test(media_data_test
  SOURCES audio_data_test.cpp
  DEPS headwarp::media headwarp_media_test_util
  LABELS data)

headwarp_add_test(media_e2e_test
  SOURCES audio_info_e2e_test.cpp
  DEPS headwarp::media headwarp_media_test_util
  LABELS e2e)
add_dependencies(media_e2e_test headwarp)
target_compile_definitions(media_e2e_test PRIVATE HEADWARP_CLI_PATH="$<TARGET_FILE:headwarp>")
