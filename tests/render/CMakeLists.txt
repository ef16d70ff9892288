# Tests of headwarp::render: unit (hand-made scenes, analytic expectations), golden (fixed poses
# of the default head against committed PNGs), data (../shared/data glTF samples and the
# scanned head), e2e (`headwarp render`).
headwarp_add_test(render_test SOURCES render_test.cpp DEPS headwarp::render TBB::tbb LABELS unit)
headwarp_add_test(region_test SOURCES region_test.cpp DEPS headwarp::render LABELS unit)
headwarp_add_test(render_golden_test SOURCES golden_test.cpp DEPS headwarp::render PkgConfig::OIIO LABELS golden)
headwarp_add_test(render_data_test SOURCES render_data_test.cpp DEPS headwarp::render LABELS data)
headwarp_add_test(render_cli_test SOURCES render_cli_test.cpp DEPS headwarp::render LABELS e2e)
headwarp_add_test(alpha_test SOURCES alpha_test.cpp DEPS headwarp::render PkgConfig::OIIO LABELS unit)
headwarp_add_test(humanoid_test SOURCES humanoid_test.cpp DEPS headwarp::render nlohmann_json::nlohmann_json LABELS unit)
headwarp_add_test(skin_test SOURCES skin_test.cpp DEPS headwarp::render nlohmann_json::nlohmann_json LABELS unit)
headwarp_add_test(skin_data_test SOURCES skin_data_test.cpp DEPS headwarp::render nlohmann_json::nlohmann_json LABELS data)
headwarp_add_test(avatar_render_test SOURCES avatar_render_test.cpp DEPS headwarp::render PkgConfig::OIIO LABELS data)
headwarp_add_test(label_golden_test SOURCES label_golden_test.cpp DEPS headwarp::render LABELS golden unit)
