// The participant test page (study/page/: index.html, app.js, style.css) and the figure
// script, compiled into the
// library so `headwarp stimuli plan` can write it into a plan folder wherever the executable
// was installed. The files are embedded verbatim at build time (study/CMakeLists.txt).
#pragma once

#include <string_view>
#include <vector>

namespace headwarp::study {

struct PageAsset {
  std::string_view name;     // file name inside PLAN_DIR/page/
  std::string_view content;  // the file's bytes
};

const std::vector<PageAsset>& PageAssets();

// scripts/plot_preferences.py (the Fig. 4-style figure), embedded the same way so that
// `headwarp analyze` can draw it from an installed executable.
std::string_view PlotPreferencesScript();

}  // namespace headwarp::study
