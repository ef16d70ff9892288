# headwarp::study: subjective-test design (stimulus plans, render jobs), the participant test
# page and the analysis of answers. nlohmann-json is private to this module.

# The test page is embedded into the library so a plan folder can be written from an installed
# executable. Editing a page file re-runs CMake (CMAKE_CONFIGURE_DEPENDS) and rebuilds this.
set(HEADWARP_PAGE_FILES index.html app.js style.css)
set(HEADWARP_PAGE_ENTRIES "")
foreach(page_file IN LISTS HEADWARP_PAGE_FILES)
  set(page_path "${CMAKE_CURRENT_SOURCE_DIR}/page/${page_file}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${page_path}")
  file(READ "${page_path}" page_content)
  string(FIND "${page_content}" ")hwpage\"" delimiter_found)
  if(NOT delimiter_found EQUAL -1)
    message(FATAL_ERROR "${page_path} contains the raw-string delimiter )hwpage\"")
  endif()
  string(APPEND HEADWARP_PAGE_ENTRIES
         "    {\"${page_file}\", R\"hwpage(${page_content})hwpage\"},\n")
endforeach()
set(plot_script "${PROJECT_SOURCE_DIR}/scripts/plot_preferences.py")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${plot_script}")
file(READ "${plot_script}" HEADWARP_PLOT_SCRIPT)
configure_file(page_assets.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/page_assets.cpp" @ONLY)

headwarp_add_library(study
  SOURCES study_spec.cpp plan.cpp render_jobs.cpp mp4_check.cpp stats.cpp analysis.cpp
          subprocess.cpp preview_render.cpp
          "${CMAKE_CURRENT_BINARY_DIR}/page_assets.cpp"
  PUBLIC_DEPS headwarp::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
