# Benchmarks: Google Benchmark programs and whole-process timing scripts.

# features: speed of the full feature set (target >= 500x real time), and F0 accuracy on
# FDA-UE (docs/features.md).
add_executable(features_bench features_bench.cpp)
target_link_libraries(features_bench PRIVATE headwarp::features benchmark::benchmark)
headwarp_set_warnings(features_bench)
add_executable(f0_eval f0_eval.cpp)
target_link_libraries(f0_eval PRIVATE headwarp::features CLI11::CLI11)
headwarp_set_warnings(f0_eval)

# render: ms per 640x720 frame of the default head against a bare primary-ray loop (target:
# default quality <= 2x the loop).
add_executable(render_bench render_bench.cpp)
target_link_libraries(render_bench PRIVATE headwarp::render benchmark::benchmark)
target_compile_definitions(render_bench PRIVATE HEADWARP_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
headwarp_set_warnings(render_bench)

# media: DecodeAudio / ResampleAudio / Mp4Writer; whole-process timings against the
# ffmpeg CLI in bench/media_timing.sh.
add_executable(media_bench media_bench.cpp)
target_link_libraries(media_bench PRIVATE headwarp::media benchmark::benchmark)
headwarp_set_warnings(media_bench)

# gmm + model: EM / density / conditional sampling; one hour of synthesis and
# training on 4.4 min of motion against motion::Reconstruct of the same frames; loading and
# training on the real data (models/corpus_shared.json) when ../shared/data is there.
add_executable(gmm_bench gmm_bench.cpp)
target_link_libraries(gmm_bench PRIVATE headwarp::gmm benchmark::benchmark)
headwarp_set_warnings(gmm_bench)
add_executable(model_bench model_bench.cpp)
target_include_directories(model_bench PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(model_bench PRIVATE headwarp::model headwarp::motion benchmark::benchmark)
target_compile_definitions(model_bench PRIVATE HEADWARP_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
headwarp_set_warnings(model_bench)

# baseline: one hour of frame-wise synthesis on one thread (target >= 100x real
# time) against one joint-GMM log-density per frame, measured in the same run.
add_executable(baseline_bench baseline_bench.cpp)
target_link_libraries(baseline_bench PRIVATE headwarp::baseline benchmark::benchmark)
target_compile_definitions(baseline_bench PRIVATE HEADWARP_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
headwarp_set_warnings(baseline_bench)

# motion: import + resample + segmentation of one hour of motion per format (target
# < 1 s), against parsing the same CSV's numbers alone, measured in the same run.
add_executable(motion_bench motion_bench.cpp)
target_link_libraries(motion_bench PRIVATE headwarp::motion benchmark::benchmark)
headwarp_set_warnings(motion_bench)
