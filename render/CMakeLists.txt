# headwarp::render: glTF scenes, scene configs, the Embree tracer, compositing and image files.
headwarp_add_library(render
  SOURCES
    camera.cpp
    compose.cpp
    embree_scene.cpp
    gltf_scene.cpp
    image_io.cpp
    incremental.cpp
    refine.cpp
    region.cpp
    renderer.cpp
    scene_config.cpp
    shading.cpp
    skin.cpp
    skinned_scene.cpp
    soft_shadow.cpp
    tangent_space.cpp
  PUBLIC_DEPS headwarp::core
  PRIVATE_DEPS embree headwarp_tinygltf PkgConfig::OIIO TBB::tbb nlohmann_json::nlohmann_json)

# The generator of the default mannequin head. scenes/default_head.glb is committed; to
# regenerate it: `cmake --build <dir> --target make_default_head` then
# `<dir>/render/make_default_head scenes/default_head.glb` (see docs/render.md).
add_executable(make_default_head "${PROJECT_SOURCE_DIR}/scenes/generator/make_default_head.cpp")
target_link_libraries(make_default_head PRIVATE headwarp::render)
headwarp_set_warnings(make_default_head)
