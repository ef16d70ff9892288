# Tests mirror the modules. Labels: unit (fast, self-contained), golden (compares against
# committed references), e2e (runs the CLI), data (reads ../shared/data; skips with a
# message when it is absent).
add_library(headwarp_test_support STATIC common/test_support.cpp common/motion_files.cpp)
add_library(headwarp::test_support ALIAS headwarp_test_support)
target_include_directories(headwarp_test_support PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(headwarp_test_support PUBLIC headwarp::core GTest::gtest)
target_compile_definitions(headwarp_test_support PRIVATE
  HEADWARP_DEFAULT_DATA_DIR="${HEADWARP_DATA_DIR}"
  HEADWARP_DEFAULT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  HEADWARP_DEFAULT_BIN_DIR="${PROJECT_BINARY_DIR}")

add_subdirectory(core)
add_subdirectory(media)
add_subdirectory(features)
add_subdirectory(motion)
add_subdirectory(gmm)
add_subdirectory(model)
add_subdirectory(baseline)
add_subdirectory(eval)
add_subdirectory(render)
add_subdirectory(study)
add_subdirectory(pipeline)
add_subdirectory(cli)
