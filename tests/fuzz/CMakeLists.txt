# libFuzzer targets, one per parser (docs/reliability.md). Built by the `fuzz` preset only
# (clang, HEADWARP_FUZZ=ON: every library is compiled with -fsanitize=fuzzer-no-link,address,
# undefined; the targets link libFuzzer's main). `headwarp_fuzz_targets` builds them all;
# scripts/fuzz.sh TARGET SECONDS runs one.
add_custom_target(headwarp_fuzz_targets)

# headwarp_add_fuzz_target(<name> DEPS ...): fuzz_<name> from fuzz_<name>.cpp.
function(headwarp_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_link_libraries(fuzz_${name} PRIVATE headwarp::core ${ARG_DEPS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(headwarp_fuzz_targets fuzz_${name})
endfunction()

headwarp_add_fuzz_target(audio DEPS headwarp::media)
headwarp_add_fuzz_target(wav_header DEPS headwarp::media)
headwarp_add_fuzz_target(bvh DEPS headwarp::motion)
headwarp_add_fuzz_target(npy DEPS headwarp::motion)
headwarp_add_fuzz_target(rotation_csv DEPS headwarp::motion)
headwarp_add_fuzz_target(marker_csv DEPS headwarp::motion)
headwarp_add_fuzz_target(gltf DEPS headwarp::render)
headwarp_add_fuzz_target(scene_config DEPS headwarp::render)
headwarp_add_fuzz_target(template_model DEPS headwarp::model headwarp::baseline)
headwarp_add_fuzz_target(corpus DEPS headwarp::model)
headwarp_add_fuzz_target(study DEPS headwarp::study)
headwarp_add_fuzz_target(answers DEPS headwarp::study)
headwarp_add_fuzz_target(plan_key DEPS headwarp::study)
