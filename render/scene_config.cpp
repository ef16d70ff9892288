// Scene config parsing. Every object is read through KeyReader, which remembers the keys it
// was asked for; whatever is left over is a misspelling or an unsupported option: an error.
#include "render/scene_config.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

#include "core/file_util.h"
#include "core/limits.h"

namespace headwarp::render {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

class KeyReader {
 public:
  KeyReader(const json& j, std::string where, std::string file)
      : j_(j), where_(std::move(where)), file_(std::move(file)) {}

  Status Error(const std::string& key, const std::string& problem) const {
    return InvalidInput(file_, "key '" + Path(key) + "' " + problem,
                        "see docs/render.md for the scene config keys");
  }
  std::string Path(const std::string& key) const {
    return where_.empty() ? key : where_ + "." + key;
  }
  bool Has(const std::string& key) {
    seen_.insert(key);
    return j_.contains(key);
  }
  const json& Get(const std::string& key) {
    seen_.insert(key);
    return j_.at(key);
  }
  Status Number(const std::string& key, double* out, double lo, double hi) {
    if (!Has(key)) return Status::Ok();
    const json& v = Get(key);
    if (!v.is_number()) return Error(key, "must be a number");
    const double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi) {
      return Error(key, "is " + v.dump() + ", outside [" + FormatD(lo) + ", " + FormatD(hi) + "]");
    }
    *out = d;
    return Status::Ok();
  }
  Status Int(const std::string& key, int* out, int lo, int hi) {
    if (!Has(key)) return Status::Ok();
    const json& v = Get(key);
    if (!v.is_number_integer()) return Error(key, "must be an integer");
    const int64_t d = v.get<int64_t>();
    if (d < lo || d > hi)
      return Error(key, "is " + v.dump() + ", outside [" + std::to_string(lo) + ", " +
                            std::to_string(hi) + "]");
    *out = static_cast<int>(d);
    return Status::Ok();
  }
  Status Bool(const std::string& key, bool* out) {
    if (!Has(key)) return Status::Ok();
    const json& v = Get(key);
    if (!v.is_boolean()) return Error(key, "must be true or false");
    *out = v.get<bool>();
    return Status::Ok();
  }
  Status String(const std::string& key, std::string* out) {
    if (!Has(key)) return Status::Ok();
    const json& v = Get(key);
    if (!v.is_string()) return Error(key, "must be a string");
    *out = v.get<std::string>();
    return Status::Ok();
  }
  Status Vector(const std::string& key, Vec3* out) {
    if (!Has(key)) return Status::Ok();
    const json& v = Get(key);
    if (!v.is_array() || v.size() != 3) return Error(key, "must be an array of 3 numbers");
    for (int i = 0; i < 3; ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
        return Error(key, "must be an array of 3 finite numbers");
      // Embree needs ray origins well inside float range; no real scene is 1000 km wide.
      if (std::abs(v[i].get<double>()) > limits::kMaxSceneCoordinateM)
        return Error(key, "component " + v[i].dump() + " is beyond the limit of +-" +
                              FormatD(limits::kMaxSceneCoordinateM) + " (metres)");
      (*out)[i] = v[i].get<double>();
    }
    return Status::Ok();
  }
  Status Color(const std::string& key, Rgb* out, double hi) {
    Vec3 v((*out)[0], (*out)[1], (*out)[2]);
    HW_RETURN_IF_ERROR(Vector(key, &v));
    for (int i = 0; i < 3; ++i) {
      if (v[i] < 0 || v[i] > hi)
        return Error(key, "components must be in [0, " + FormatD(hi) + "]");
      (*out)[i] = v[i];
    }
    return Status::Ok();
  }
  // The error for the first key nobody asked for.
  Status Finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it) {
      if (!seen_.count(it.key())) {
        return InvalidInput(
            file_, "unknown key '" + Path(it.key()) + "'",
            "remove it or fix its spelling (see docs/render.md for the scene config keys)");
      }
    }
    return Status::Ok();
  }

 private:
  static std::string FormatD(double d) {
    std::string s = std::to_string(d);
    while (s.size() > 1 && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
  }
  const json& j_;
  std::string where_;
  std::string file_;
  std::set<std::string> seen_;
};

Status RequireObject(const json& j, const std::string& key, const std::string& file) {
  if (!j.is_object()) return InvalidInput(file, "key '" + key + "' must be an object");
  return Status::Ok();
}

// "rig": {"head_joints": {"neck_01": 0.4, "Head": 0.6}, "pose_deg": {"upperarm_l": [0, 0, -75]}}
Result<RigConfig> ParseRig(const json& j, const std::string& file) {
  HW_RETURN_IF_ERROR(RequireObject(j, "rig", file));
  KeyReader rr(j, "rig", file);
  RigConfig rig;
  if (!rr.Has("head_joints") || !rr.Get("head_joints").is_object() ||
      rr.Get("head_joints").empty()) {
    return rr.Error("head_joints",
                    "must be an object of joint names and shares of the head rotation, e.g. "
                    "{\"neck_01\": 0.4, \"Head\": 0.6}");
  }
  double sum = 0;
  for (const auto& [name, share] : rr.Get("head_joints").items()) {
    if (!share.is_number() || !(share.get<double>() > 0) || share.get<double>() > 1) {
      return rr.Error("head_joints." + name, "must be a share in (0, 1]");
    }
    rig.head_joints.emplace_back(name, share.get<double>());
    sum += share.get<double>();
  }
  if (std::abs(sum - 1) > 1e-6) {
    return rr.Error("head_joints", "shares sum to " + std::to_string(sum) +
                                       "; they must sum to 1 so that the head turns as far as "
                                       "the curve says");
  }
  if (rr.Has("pose_deg")) {
    const json& pj = rr.Get("pose_deg");
    if (!pj.is_object()) return rr.Error("pose_deg", "must be an object of joint names");
    KeyReader pr(pj, "rig.pose_deg", file);
    for (const auto& item : pj.items()) {
      Vec3 v = Vec3::Zero();
      HW_RETURN_IF_ERROR(pr.Vector(item.key(), &v));
      if (v.norm() > 360) return pr.Error(item.key(), "turns more than 360 degrees");
      rig.pose_deg.emplace_back(item.key(), v);
    }
  }
  HW_RETURN_IF_ERROR(rr.Finish());
  return rig;
}

// "morph_weights": {"Face": [0.0, 0.5]}
Result<std::vector<MorphWeightsConfig>> ParseMorphWeights(const json& j, const std::string& file) {
  HW_RETURN_IF_ERROR(RequireObject(j, "morph_weights", file));
  std::vector<MorphWeightsConfig> out;
  for (const auto& [mesh, w] : j.items()) {
    MorphWeightsConfig mw;
    mw.mesh = mesh;
    if (!w.is_array() || w.empty()) {
      return InvalidInput(file, "key 'morph_weights." + mesh + "' must be an array of weights");
    }
    for (const json& x : w) {
      if (!x.is_number() || !std::isfinite(x.get<double>()) || std::abs(x.get<double>()) > 10) {
        return InvalidInput(file,
                            "key 'morph_weights." + mesh + "' must hold numbers in [-10, 10]");
      }
      mw.weights.push_back(x.get<double>());
    }
    out.push_back(std::move(mw));
  }
  return out;
}

}  // namespace

std::string_view QualityName(Quality q) {
  switch (q) {
    case Quality::kDraft:
      return "draft";
    case Quality::kDefault:
      return "default";
    case Quality::kHigh:
      return "high";
  }
  return "default";
}

Result<Quality> ParseQuality(std::string_view text) {
  if (text == "draft") return Quality::kDraft;
  if (text == "default") return Quality::kDefault;
  if (text == "high") return Quality::kHigh;
  return InvalidInput("", "unknown quality '" + std::string(text) + "'",
                      "use draft, default or high");
}

Result<SceneConfig> ParseSceneConfig(std::string_view json_text, const fs::path& path_for_messages,
                                     const fs::path& base_dir) {
  const std::string file = path_for_messages.string();
  json root;
  try {
    root = json::parse(json_text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for 1e999
    return InvalidInput(file, std::string("is not valid JSON: ") + e.what(), "fix the syntax");
  }
  if (!root.is_object()) return InvalidInput(file, "must hold a JSON object");
  SceneConfig c;
  c.config_path = path_for_messages;
  KeyReader r(root, "", file);
  std::string gltf;
  HW_RETURN_IF_ERROR(r.String("gltf", &gltf));
  if (gltf.empty())
    return InvalidInput(file, "key 'gltf' (the model file) is missing",
                        "add \"gltf\": \"head.glb\"");
  c.gltf = fs::path(gltf).is_absolute() ? fs::path(gltf) : base_dir / gltf;

  if (r.Has("rig")) {
    HW_ASSIGN_OR_RETURN(RigConfig rig, ParseRig(r.Get("rig"), file));
    c.rig = std::move(rig);
  }
  if (r.Has("morph_weights")) {
    HW_ASSIGN_OR_RETURN(c.morph_weights, ParseMorphWeights(r.Get("morph_weights"), file));
  }
  if (!r.Has("head") && !c.rig)
    return InvalidInput(file, "key 'head' is missing",
                        "add \"head\": {\"node\": ..., \"pivot\": [x, y, z]}");
  if (r.Has("head")) {
    const json& h = r.Get("head");
    HW_RETURN_IF_ERROR(RequireObject(h, "head", file));
    KeyReader hr(h, "head", file);
    if (c.rig && (h.contains("node") || h.contains("pivot"))) {
      return InvalidInput(file, "key 'head' has 'node' or 'pivot', but 'rig' turns the head",
                          "keep only head.gain and head.axes with a rig");
    }
    HW_RETURN_IF_ERROR(hr.String("node", &c.head_node));
    if (c.head_node.empty() && !c.rig)
      return hr.Error("node", "is missing or empty (the name of the node that moves)");
    HW_RETURN_IF_ERROR(hr.Vector("pivot", &c.pivot));
    HW_RETURN_IF_ERROR(hr.Number("gain", &c.gain, -10, 10));
    if (hr.Has("axes")) {
      const json& a = hr.Get("axes");
      if (!a.is_array() || a.size() != 3) return hr.Error("axes", "must be a 3x3 array (rows)");
      for (int i = 0; i < 3; ++i) {
        if (!a[i].is_array() || a[i].size() != 3)
          return hr.Error("axes", "must be a 3x3 array (rows)");
        for (int k = 0; k < 3; ++k) {
          if (!a[i][k].is_number()) return hr.Error("axes", "must hold numbers");
          c.axes(i, k) = a[i][k].get<double>();
        }
      }
      if ((c.axes * c.axes.transpose() - Mat3::Identity()).norm() > 1e-6 ||
          c.axes.determinant() < 0) {
        return hr.Error("axes", "must be a rotation matrix (orthonormal rows, determinant +1)");
      }
    }
    HW_RETURN_IF_ERROR(hr.Finish());
  }
  if (r.Has("camera")) {
    const json& cj = r.Get("camera");
    HW_RETURN_IF_ERROR(RequireObject(cj, "camera", file));
    KeyReader cr(cj, "camera", file);
    CameraConfig& cam = c.camera;
    std::string mode = "fit";
    HW_RETURN_IF_ERROR(cr.String("mode", &mode));
    if (mode != "fit" && mode != "look_at")
      return cr.Error("mode", "must be \"fit\" or \"look_at\"");
    cam.fit_to_head = mode == "fit";
    HW_RETURN_IF_ERROR(cr.Vector("position", &cam.position));
    HW_RETURN_IF_ERROR(cr.Vector("target", &cam.target));
    HW_RETURN_IF_ERROR(cr.Vector("up", &cam.up));
    HW_RETURN_IF_ERROR(cr.Number("vfov_deg", &cam.vfov_deg, 1, 150));
    HW_RETURN_IF_ERROR(cr.Vector("fit_direction", &cam.fit_direction));
    HW_RETURN_IF_ERROR(cr.Number("fit_margin", &cam.fit_margin, 0.1, 100));
    HW_RETURN_IF_ERROR(cr.Number("fit_offset", &cam.fit_offset, -10, 10));
    HW_RETURN_IF_ERROR(cr.Finish());
    if (cam.up.norm() == 0 || cam.fit_direction.norm() == 0)
      return cr.Error("up", "and fit_direction must be non-zero");
    if (!cam.fit_to_head && (cam.position - cam.target).norm() == 0)
      return cr.Error("position", "equals the target");
  }
  if (r.Has("lights")) {
    const json& lj = r.Get("lights");
    if (!lj.is_array()) return InvalidInput(file, "key 'lights' must be an array of light objects");
    for (size_t i = 0; i < lj.size(); ++i) {
      const std::string where = "lights[" + std::to_string(i) + "]";
      HW_RETURN_IF_ERROR(RequireObject(lj[i], where, file));
      KeyReader lr(lj[i], where, file);
      LightConfig l;
      HW_RETURN_IF_ERROR(lr.String("name", &l.name));
      HW_RETURN_IF_ERROR(lr.Vector("direction_to_light", &l.direction_to_light));
      if (l.direction_to_light.norm() == 0)
        return lr.Error("direction_to_light", "must be non-zero");
      l.direction_to_light.normalize();
      HW_RETURN_IF_ERROR(lr.Color("color", &l.color, 1000));
      HW_RETURN_IF_ERROR(lr.Number("intensity", &l.intensity, 0, 1000));
      HW_RETURN_IF_ERROR(lr.Number("angular_radius_deg", &l.angular_radius_deg, 0, 45));
      HW_RETURN_IF_ERROR(lr.Bool("shadows", &l.shadows));
      HW_RETURN_IF_ERROR(lr.Finish());
      c.lights.push_back(l);
    }
  }
  if (r.Has("ambient")) {
    const json& aj = r.Get("ambient");
    HW_RETURN_IF_ERROR(RequireObject(aj, "ambient", file));
    KeyReader ar(aj, "ambient", file);
    HW_RETURN_IF_ERROR(ar.Color("sky", &c.ambient_sky, 1000));
    HW_RETURN_IF_ERROR(ar.Color("ground", &c.ambient_ground, 1000));
    HW_RETURN_IF_ERROR(ar.Finish());
  }
  if (r.Has("background")) {
    const json& bj = r.Get("background");
    HW_RETURN_IF_ERROR(RequireObject(bj, "background", file));
    KeyReader br(bj, "background", file);
    HW_RETURN_IF_ERROR(br.Color("top_srgb", &c.background_top, 1));
    HW_RETURN_IF_ERROR(br.Color("bottom_srgb", &c.background_bottom, 1));
    HW_RETURN_IF_ERROR(br.Finish());
  }
  if (r.Has("material")) {
    const json& mj = r.Get("material");
    HW_RETURN_IF_ERROR(RequireObject(mj, "material", file));
    KeyReader mr(mj, "material", file);
    std::string tex;
    HW_RETURN_IF_ERROR(mr.String("base_color_texture", &tex));
    HW_RETURN_IF_ERROR(mr.Bool("base_color_texture_flip_v", &c.base_color_texture_flip_v));
    if (!tex.empty())
      c.base_color_texture = fs::path(tex).is_absolute() ? fs::path(tex) : base_dir / tex;
    if (mr.Has("base_color")) {
      Rgb rgb{1, 1, 1};
      HW_RETURN_IF_ERROR(mr.Color("base_color", &rgb, 1));
      c.base_color_override = rgb;
    }
    HW_RETURN_IF_ERROR(mr.Number("roughness", &c.roughness_override, 0, 1));
    HW_RETURN_IF_ERROR(mr.Finish());
  }
  if (r.Has("output")) {
    const json& oj = r.Get("output");
    HW_RETURN_IF_ERROR(RequireObject(oj, "output", file));
    KeyReader orr(oj, "output", file);
    HW_RETURN_IF_ERROR(
        orr.Int("width_px", &c.width_px, limits::kMinImageSidePx, limits::kMaxImageSidePx));
    HW_RETURN_IF_ERROR(
        orr.Int("height_px", &c.height_px, limits::kMinImageSidePx, limits::kMaxImageSidePx));
    std::string q;
    HW_RETURN_IF_ERROR(orr.String("quality", &q));
    if (!q.empty()) {
      auto parsed = ParseQuality(q);
      if (!parsed.ok()) return orr.Error("quality", "must be draft, default or high");
      c.quality = *parsed;
    }
    HW_RETURN_IF_ERROR(orr.Finish());
  }
  std::string comment;
  HW_RETURN_IF_ERROR(r.String("comment", &comment));  // free text for humans
  HW_RETURN_IF_ERROR(r.Finish());
  return c;
}

Result<SceneConfig> LoadSceneConfig(const fs::path& path) {
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return GuardParser(path.string(),
                     [&] { return ParseSceneConfig(text, path, path.parent_path()); });
}

}  // namespace headwarp::render
