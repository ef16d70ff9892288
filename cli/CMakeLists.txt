# The executables: `headwarp <command>`. Each command lives in its own *_command.cpp and is
# registered in main.cpp; commands call one library entry point each.
add_executable(headwarp
  main.cpp
  audio_info_command.cpp)
target_include_directories(headwarp PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(headwarp PRIVATE headwarp::core headwarp::media CLI11::CLI11)
headwarp_set_warnings(headwarp)
