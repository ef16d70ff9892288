// Scene configuration: what `scenes/*.json` says about a head to render.
//
// A scene config names a glTF file, the node that is the head (everything under that node
// moves with it), the pivot the head turns about (the neck, not the head's centre, in the
// model's world coordinates, metres for the default head), how the project's rotation
// convention maps onto the model, the camera, the lights, the background, an optional
// base-colour texture to attach when the file references none, and the output resolution
// and quality. Relative paths are relative to the config file's folder. A rigged model has a
// `rig` section instead of a head node and pivot (the joints that turn the head and a static
// pose of the others); `morph_weights` sets blend-shape weights of any model.
//
// Rotation convention (docs/architecture.md): r = theta * axis, radians, head relative to
// torso, glTF axes (+X subject's left, +Y up, +Z out of the face). The model-space rotation
// vector is `gain * axes * r`; `axes` is identity for a model that follows glTF axes.
//
// Loading: parse JSON -> check every key (an unknown key is an error naming the key and the
// file, so misspellings never pass silently) -> check ranges -> resolve paths.
//
//   HW_ASSIGN_OR_RETURN(SceneConfig config, render::LoadSceneConfig("scenes/default.json"));
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/rotation.h"
#include "core/status.h"

namespace headwarp::render {

enum class Quality {
  kDraft,    // one sample per pixel, hard shadows: previews and tests of geometry
  kDefault,  // adaptive anti-aliasing on edges, anti-aliased soft shadow edges
  kHigh,     // more edge samples and a lower edge threshold: stills for papers
};
std::string_view QualityName(Quality q);
Result<Quality> ParseQuality(std::string_view text);

using Rgb = std::array<double, 3>;

struct CameraConfig {
  // Either an explicit pose (position + target) or a framing fitted to the head's bounds.
  bool fit_to_head = true;
  Vec3 position{0, 0, 1};  // world, model units (used when !fit_to_head)
  Vec3 target{0, 0, 0};    // world (used when !fit_to_head)
  Vec3 up{0, 1, 0};
  double vfov_deg = 22.0;
  // Fitting: the camera looks along -`fit_direction` at the head's bounding-box centre
  // (shifted by `fit_offset` times the box height) from the distance at which the box
  // height times `fit_margin` fills the vertical field of view.
  Vec3 fit_direction{0, 0, 1};
  double fit_margin = 1.6;
  double fit_offset = -0.15;
};

struct LightConfig {
  std::string name;                  // "key", "fill", "rim": for messages only
  Vec3 direction_to_light{0, 0, 1};  // world, normalised on load
  Rgb color{1, 1, 1};                // linear
  double intensity = 1.0;
  // > 0: soft shadow edges. Not an area light: the shadow is traced along the direction
  // and blurred in the image, radius round(angular_radius_deg * height_px / 720) pixels
  // (soft_shadow.h); 0 or draft quality: a hard edge.
  double angular_radius_deg = 0.0;
  bool shadows = false;
};

// A rigged (skinned) model: the joints that carry the head's rotation and a static pose of
// others (render/skin.h). Joint names are the skin's node names.
struct RigConfig {
  // Joint name and its share of the head rotation; shares in (0, 1] summing to 1, the joints
  // on one chain (e.g. {"neck_01", 0.4}, {"Head", 0.6}).
  std::vector<std::pair<std::string, double>> head_joints;
  // Joint name and a rotation vector in degrees, world (glTF) axes, about the joint's origin
  // (e.g. {"upperarm_l", {0, 0, -75}} lowers the left arm of a T-pose).
  std::vector<std::pair<std::string, Vec3>> pose_deg;
};

// Static morph-target weights of one mesh (by the file's mesh name), one per target.
struct MorphWeightsConfig {
  std::string mesh;
  std::vector<double> weights;
};

struct SceneConfig {
  std::filesystem::path config_path;  // for messages
  std::filesystem::path gltf;         // resolved against the config's folder
  std::string head_node;              // node name; it and its descendants move ("*": all)
  Vec3 pivot{0, 0, 0};                // world coordinates of the neck pivot
  // Set for a skinned model: its joints turn the head, `head_node` and `pivot` are unused.
  std::optional<RigConfig> rig;
  std::vector<MorphWeightsConfig> morph_weights;  // overrides of the file's default weights
  Mat3 axes = Mat3::Identity();                   // project axes -> model axes
  double gain = 1.0;                              // scales the rotation angle
  CameraConfig camera;
  std::vector<LightConfig> lights;
  Rgb ambient_sky{0.18, 0.18, 0.2};         // linear radiance from above (hemisphere light)
  Rgb ambient_ground{0.06, 0.055, 0.05};    // linear radiance from below
  Rgb background_top{0.42, 0.43, 0.45};     // sRGB [0,1], vertical gradient top ("top_srgb")
  Rgb background_bottom{0.30, 0.31, 0.33};  // sRGB [0,1], bottom ("bottom_srgb")
  std::optional<std::filesystem::path> base_color_texture;  // attached to untextured materials
  bool base_color_texture_flip_v = false;  // the attached image's rows run bottom-up (OpenGL UVs)
  std::optional<Rgb> base_color_override;  // linear; replaces every material's
  double roughness_override = -1;          // < 0: keep the file's value
  int width_px = 640;
  int height_px = 720;
  Quality quality = Quality::kDefault;
};

// Reads and validates a scene config. Errors name the file and the key.
Result<SceneConfig> LoadSceneConfig(const std::filesystem::path& path);
// The same from JSON text; relative paths resolve against `base_dir`.
Result<SceneConfig> ParseSceneConfig(std::string_view json_text,
                                     const std::filesystem::path& path_for_messages,
                                     const std::filesystem::path& base_dir);

}  // namespace headwarp::render
