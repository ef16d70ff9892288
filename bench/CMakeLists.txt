# Benchmarks: Google Benchmark programs and whole-process timing scripts.

# headwarp_add_bench(NAME DEPS lib... [SOURCE_DIR]): the program NAME from NAME.cpp, linked to
# DEPS, with the project's warnings; SOURCE_DIR gives it HEADWARP_BENCH_SOURCE_DIR (the tree,
# for models/ and scenes/).
function(headwarp_add_bench name)
  cmake_parse_arguments(B "SOURCE_DIR" "" "DEPS" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${B_DEPS})
  if(B_SOURCE_DIR)
    target_compile_definitions(${name} PRIVATE HEADWARP_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  endif()
  headwarp_set_warnings(${name})
endfunction()

# features: speed of the full feature set (target >= 500x real time), and F0 accuracy on
# FDA-UE (docs/features.md).
headwarp_add_bench(features_bench DEPS headwarp::features benchmark::benchmark)
headwarp_add_bench(f0_eval DEPS headwarp::features CLI11::CLI11)

# render: ms per 640x720 frame of the default head against a bare primary-ray loop (target:
# default quality <= 2x the loop).
headwarp_add_bench(render_bench DEPS headwarp::render benchmark::benchmark SOURCE_DIR)

# media: DecodeAudio / ResampleAudio / Mp4Writer; whole-process timings against the
# ffmpeg CLI in bench/media_timing.sh.
headwarp_add_bench(media_bench DEPS headwarp::media benchmark::benchmark)

# gmm + model: EM / density / conditional sampling; one hour of synthesis and
# training on 4.4 min of motion against motion::Reconstruct of the same frames; loading and
# training on the real data (models/corpus_shared.json) when ../shared/data is there.
headwarp_add_bench(gmm_bench DEPS headwarp::gmm benchmark::benchmark)
headwarp_add_bench(model_bench DEPS headwarp::model headwarp::motion benchmark::benchmark
                   SOURCE_DIR)
target_include_directories(model_bench PRIVATE "${PROJECT_SOURCE_DIR}")

# baseline: one hour of frame-wise synthesis on one thread (target >= 100x real
# time) against one joint-GMM log-density per frame, measured in the same run.
headwarp_add_bench(baseline_bench DEPS headwarp::baseline benchmark::benchmark SOURCE_DIR)

# motion: import + resample + segmentation of one hour of motion per format (target
# < 1 s), against parsing the same CSV's numbers alone, measured in the same run.
headwarp_add_bench(motion_bench DEPS headwarp::motion benchmark::benchmark)
headwarp_add_bench(frame_profile DEPS headwarp::render SOURCE_DIR)
