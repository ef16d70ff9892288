# headwarp: speech-driven head motion by template warping (Braude, Shimodaira, Ben Youssef),
# with the frame-wise baseline, an Embree renderer and perception-study tooling.
cmake_minimum_required(VERSION 3.25)
project(headwarp VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(HEADWARP_WERROR "Treat warnings as errors" OFF)
option(HEADWARP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(HEADWARP_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset)" OFF)
option(HEADWARP_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(HEADWARP_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
# A test's own sources (assertions, fixtures, small references) cost more to optimise than to
# run, so the ci preset compiles them at -O1, the libraries they test at -O2. (Not -O0: test
# fixtures that build data with Eigen then run several times slower.)
set(HEADWARP_TEST_OPTIMIZATION "" CACHE STRING
    "Optimisation flag for the tests' own sources, e.g. -O1 (empty: the build type's)")
set(HEADWARP_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Third-party data for tests labelled 'data' (never committed)")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
  set(CMAKE_C_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(HeadwarpHelpers)
include(HeadwarpDependencies)

# Modules, lowest layer first; dependencies point downward only (docs/architecture.md).
add_subdirectory(core)
add_subdirectory(media)
add_subdirectory(synth/features)
add_subdirectory(synth/motion)
add_subdirectory(synth/gmm)
add_subdirectory(synth/model)
add_subdirectory(synth/baseline)
add_subdirectory(synth/eval)
add_subdirectory(render)
add_subdirectory(study)
add_subdirectory(pipeline)
add_subdirectory(cli)

if(HEADWARP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HEADWARP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(HEADWARP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
