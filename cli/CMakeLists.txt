# The executables: `headwarp <command>`. Each command lives in its own *_command.cpp and is
# registered in main.cpp; commands call one library entry point each.
add_executable(headwarp
  main.cpp
  run_app.cpp
  audio_info_command.cpp
  features_command.cpp
  train_command.cpp
  synth_command.cpp
  evaluate_command.cpp
  adapt_command.cpp
  convert_motion_command.cpp
  motion_read_options.cpp
  analyze_motion_command.cpp
  render_command.cpp
  render_compare_command.cpp
  stimuli_command.cpp
  analyze_command.cpp
  framewise_command.cpp)
target_include_directories(headwarp PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(headwarp PRIVATE headwarp::core headwarp::media headwarp::render CLI11::CLI11)
headwarp_set_warnings(headwarp)
target_link_libraries(headwarp PRIVATE headwarp::model headwarp::features)
target_link_libraries(headwarp PRIVATE headwarp::motion)
target_link_libraries(headwarp PRIVATE headwarp::pipeline)
target_link_libraries(headwarp PRIVATE headwarp::study)
target_link_libraries(headwarp PRIVATE headwarp::baseline headwarp::eval headwarp::eval_systems)

# The user's main job as its own executable: render-compare STORY (same as the subcommand).
add_executable(render-compare render_compare_main.cpp run_app.cpp render_compare_command.cpp
                              motion_read_options.cpp)
target_include_directories(render-compare PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(render-compare PRIVATE headwarp::core headwarp::pipeline headwarp::motion
                                             CLI11::CLI11)
headwarp_set_warnings(render-compare)

# `cmake --install BUILD --prefix PREFIX`: PREFIX/bin/{headwarp,render-compare} and the shipped
# models and scenes in PREFIX/share/headwarp, where ResourceRoot() finds them from the
# executable's own path (core/resources.h); HEADWARP_HOME overrides it.
install(TARGETS headwarp render-compare RUNTIME DESTINATION bin)
install(DIRECTORY "${PROJECT_SOURCE_DIR}/models/" DESTINATION share/headwarp/models
        FILES_MATCHING PATTERN "*.json")
install(DIRECTORY "${PROJECT_SOURCE_DIR}/scenes/" DESTINATION share/headwarp/scenes
        PATTERN "generator" EXCLUDE)
