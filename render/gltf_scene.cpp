// The glTF reader: tinygltf parses, this file validates everything tinygltf does not
// (docs/references.md §4.5: out-of-range indices, node cycles and infinite positions load
// silently).
#include "render/gltf_scene.h"

#include <tiny_gltf.h>

#include <nlohmann/json.hpp>

#include <OpenImageIO/imageio.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <type_traits>

#include "core/file_util.h"
#include "core/image.h"
#include "core/limits.h"
#include "core/log.h"
#include "render/skin.h"

namespace headwarp::render {
namespace {

namespace fs = std::filesystem;

struct Reader {
  const tinygltf::Model& model;
  std::string file;  // for messages

  Status Error(const std::string& problem, const std::string& fix = {}) const {
    return InvalidInput(file, problem, fix);
  }

  // The bytes of `count` elements of `elem_size` bytes with `stride` from a buffer view;
  // checks every range against the buffer.
  Result<std::vector<const uint8_t*>> Elements(int view_index, size_t byte_offset, size_t count,
                                               size_t elem_size, size_t stride_override,
                                               const std::string& what) const {
    if (view_index < 0 || view_index >= static_cast<int>(model.bufferViews.size())) {
      return Error(what + ": bufferView " + std::to_string(view_index) + " does not exist");
    }
    const tinygltf::BufferView& view = model.bufferViews[view_index];
    if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size())) {
      return Error(what + ": buffer " + std::to_string(view.buffer) + " does not exist");
    }
    const tinygltf::Buffer& buffer = model.buffers[view.buffer];
    const size_t stride =
        stride_override ? stride_override : (view.byteStride ? view.byteStride : elem_size);
    if (stride < elem_size) {
      return Error(what + ": byteStride " + std::to_string(stride) +
                   " is smaller than an element (" + std::to_string(elem_size) + " bytes)");
    }
    if (view.byteOffset > buffer.data.size() ||
        view.byteLength > buffer.data.size() - view.byteOffset) {
      return Error(what + ": bufferView " + std::to_string(view_index) +
                       " runs past the end of buffer " + std::to_string(view.buffer) + " (" +
                       std::to_string(buffer.data.size()) + " bytes)",
                   "the .bin file may be truncated or the wrong one");
    }
    if (count > 0) {
      const size_t last_end = byte_offset + (count - 1) * stride + elem_size;
      if (last_end > view.byteLength || byte_offset > view.byteLength) {
        return Error(what + ": " + std::to_string(count) + " elements at offset " +
                     std::to_string(byte_offset) + " run past the end of bufferView " +
                     std::to_string(view_index) + " (" + std::to_string(view.byteLength) +
                     " bytes)");
      }
    }
    std::vector<const uint8_t*> out(count);
    const uint8_t* base = buffer.data.data() + view.byteOffset + byte_offset;
    for (size_t i = 0; i < count; ++i) out[i] = base + i * stride;
    return out;
  }

  static int ComponentSize(int type) {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_BYTE:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return 1;
      case TINYGLTF_COMPONENT_TYPE_SHORT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return 2;
      case TINYGLTF_COMPONENT_TYPE_INT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return 4;
      default:
        return 0;
    }
  }

  static double ReadComponent(const uint8_t* p, int type, bool normalized) {
    switch (type) {
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float f;
        std::memcpy(&f, p, 4);
        return f;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
        const double v = *p;
        return normalized ? v / 255.0 : v;
      }
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        const double v = static_cast<int8_t>(*p);
        return normalized ? std::max(v / 127.0, -1.0) : v;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t u;
        std::memcpy(&u, p, 2);
        return normalized ? u / 65535.0 : u;
      }
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t s;
        std::memcpy(&s, p, 2);
        return normalized ? std::max(s / 32767.0, -1.0) : s;
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t u;
        std::memcpy(&u, p, 4);
        return normalized ? u / 4294967295.0 : u;
      }
      case TINYGLTF_COMPONENT_TYPE_INT: {
        int32_t s;
        std::memcpy(&s, p, 4);
        return s;
      }
      default:
        return 0;
    }
  }

  // An accessor as doubles, `components` per element; sparse accessors are densified.
  Result<std::vector<double>> ReadAccessor(int index, int expected_type,
                                           const std::string& what) const {
    if (index < 0 || index >= static_cast<int>(model.accessors.size())) {
      return Error(what + ": accessor " + std::to_string(index) + " does not exist");
    }
    const tinygltf::Accessor& acc = model.accessors[index];
    const std::string name = what + " (accessor " + std::to_string(index) + ")";
    if (expected_type >= 0 && acc.type != expected_type) {
      return Error(name + ": has type " + std::to_string(acc.type) + ", expected " +
                   std::to_string(expected_type));
    }
    const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(acc.type));
    const int csize = ComponentSize(acc.componentType);
    if (components <= 0 || csize <= 0)
      return Error(name + ": unknown component type or element type");
    if (acc.count > (size_t{1} << 28))
      return Error(name + ": count " + std::to_string(acc.count) + " is implausibly large");
    std::vector<double> out(acc.count * components, 0.0);
    if (acc.bufferView >= 0) {
      HW_ASSIGN_OR_RETURN(auto elems, Elements(acc.bufferView, acc.byteOffset, acc.count,
                                               size_t(components) * csize, 0, name));
      for (size_t i = 0; i < acc.count; ++i) {
        for (int c = 0; c < components; ++c) {
          out[i * components + c] =
              ReadComponent(elems[i] + c * csize, acc.componentType, acc.normalized);
        }
      }
    }
    if (acc.sparse.isSparse) {
      const auto& sp = acc.sparse;
      if (sp.count <= 0 || static_cast<size_t>(sp.count) > acc.count) {
        return Error(name + ": sparse count " + std::to_string(sp.count) + " is out of range");
      }
      const int isize = ComponentSize(sp.indices.componentType);
      if (isize <= 0 || sp.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
        return Error(name + ": sparse indices have an invalid component type");
      }
      HW_ASSIGN_OR_RETURN(
          auto idx,
          Elements(sp.indices.bufferView, size_t(std::max(0, sp.indices.byteOffset)),
                   size_t(sp.count), size_t(isize), size_t(isize), name + " sparse indices"));
      HW_ASSIGN_OR_RETURN(auto vals,
                          Elements(sp.values.bufferView, size_t(std::max(0, sp.values.byteOffset)),
                                   size_t(sp.count), size_t(components) * csize,
                                   size_t(components) * csize, name + " sparse values"));
      for (int k = 0; k < sp.count; ++k) {
        const double target = ReadComponent(idx[k], sp.indices.componentType, false);
        if (target < 0 || target >= static_cast<double>(acc.count)) {
          return Error(name + ": sparse index " + std::to_string(static_cast<int64_t>(target)) +
                       " is outside the accessor's " + std::to_string(acc.count) + " elements");
        }
        for (int c = 0; c < components; ++c) {
          out[size_t(target) * components + c] =
              ReadComponent(vals[k] + c * csize, acc.componentType, acc.normalized);
        }
      }
    }
    return out;
  }
};

Eigen::Matrix4d NodeLocalMatrix(const tinygltf::Node& n) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) m(r, c) = n.matrix[c * 4 + r];  // column-major
    return m;
  }
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity(), r = Eigen::Matrix4d::Identity(),
                  s = Eigen::Matrix4d::Identity();
  if (n.translation.size() == 3)
    t.block<3, 1>(0, 3) = Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]);
  if (n.rotation.size() == 4) {
    Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1],
                         n.rotation[2]);  // glTF: x, y, z, w
    if (q.norm() > 0) q.normalize();
    r.block<3, 3>(0, 0) = q.toRotationMatrix();
  }
  if (n.scale.size() == 3)
    s.diagonal().head<3>() = Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]);
  return t * r * s;
}

WrapMode ToWrap(int mode) {
  switch (mode) {
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
      return WrapMode::kClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
      return WrapMode::kMirroredRepeat;
    default:
      return WrapMode::kRepeat;
  }
}

}  // namespace

// Smooth (area-weighted) vertex normals; vertices of degenerate-only triangles get +Y.
void ComputeNormals(Primitive& p) {
  const size_t nv = p.num_vertices();
  std::vector<double> acc(nv * 3, 0.0);
  for (size_t t = 0; t < p.num_triangles(); ++t) {
    const uint32_t* tri = &p.indices[t * 3];
    Eigen::Vector3d v[3];
    for (int k = 0; k < 3; ++k)
      v[k] = Eigen::Vector3d(p.positions[tri[k] * 3], p.positions[tri[k] * 3 + 1],
                             p.positions[tri[k] * 3 + 2]);
    const Eigen::Vector3d n = (v[1] - v[0]).cross(v[2] - v[0]);  // length = 2 * area
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) acc[tri[k] * 3 + c] += n[c];
  }
  p.normals.assign(nv * 3, 0.0f);
  for (size_t i = 0; i < nv; ++i) {
    Eigen::Vector3d n(acc[i * 3], acc[i * 3 + 1], acc[i * 3 + 2]);
    const double len = n.norm();
    n = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d(0, 1, 0);
    for (int c = 0; c < 3; ++c) p.normals[i * 3 + c] = static_cast<float>(n[c]);
  }
}

namespace {

Result<Texture> TextureFromPixels(const unsigned char* pixels, int w, int h, int channels, int bits,
                                  const std::string& source, const std::string& file,
                                  bool srgb = true) {
  if (w <= 0 || h <= 0 || channels <= 0 || (bits != 8 && bits != 16)) {
    return InvalidInput(file,
                        "image '" + source + "' could not be decoded (" + std::to_string(w) + "x" +
                            std::to_string(h) + ", " + std::to_string(channels) + " channels)",
                        "check that the image file exists and is a PNG or JPEG");
  }
  Texture t;
  t.width = w;
  t.height = h;
  t.source = source;
  const int top = bits == 8 ? 255 : 65535;
  t.color_of_code.resize(top + 1);
  t.alpha_of_code.resize(top + 1);
  for (int i = 0; i <= top; ++i) {
    const float raw = static_cast<float>(i) / static_cast<float>(top);
    t.color_of_code[i] = srgb ? SrgbToLinear(raw) : raw;
    t.alpha_of_code[i] = raw;
  }
  // Which channel feeds R, G, B and A (grey images repeat their one channel; -1: opaque).
  const int from[4] = {0, channels >= 3 ? 1 : 0, channels >= 3 ? 2 : 0,
                       channels == 4   ? 3
                       : channels == 2 ? 1
                                       : -1};
  t.has_alpha = from[3] >= 0;
  const size_t n = size_t(w) * h;
  auto fill = [&](auto& codes, auto read) {
    codes.resize(n * 4);
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < 4; ++c)
        codes[i * 4 + c] = static_cast<typename std::decay_t<decltype(codes)>::value_type>(
            from[c] >= 0 ? read(i * channels + from[c]) : top);
  };
  if (bits == 8) {
    fill(t.codes8, [&](size_t k) { return pixels[k]; });
  } else {
    fill(t.codes16, [&](size_t k) {
      uint16_t u;
      std::memcpy(&u, pixels + k * 2, 2);
      return u;
    });
  }
  return t;
}

}  // namespace

void Texture::FlipRows() {
  const size_t row = size_t(width) * 4;
  auto flip = [&](auto& codes) {
    if (codes.empty()) return;
    for (int y = 0; y < height / 2; ++y)
      std::swap_ranges(codes.begin() + y * row, codes.begin() + (y + 1) * row,
                       codes.begin() + (height - 1 - y) * row);
  };
  flip(codes8);
  flip(codes16);
}

namespace {

Status CheckExtensions(const tinygltf::Model& model, const std::string& file) {
  static const std::set<std::string> kIgnorable = {"KHR_materials_emissive_strength",
                                                   "KHR_texture_transform",
                                                   "KHR_materials_specular", "KHR_materials_ior"};
  for (const std::string& ext : model.extensionsRequired) {
    if (!kIgnorable.count(ext)) {
      return Unsupported(
          file, "requires the glTF extension " + ext + ", which this renderer does not implement",
          "export the model without " + ext);
    }
  }
  for (const std::string& ext : model.extensionsUsed) {
    if (ext == "KHR_texture_transform") {
      LogWarning(
          file +
          ": uses KHR_texture_transform, which is ignored (textures are drawn untransformed)");
    }
  }
  return Status::Ok();
}

// tinygltf silently ignores members of the wrong JSON type (a string "name": 42, an
// object given as an array, an index of -1). This pass checks the types of the members glTF
// 2.0 defines before tinygltf reads the file, so such files fail with the member's path.
Status CheckJsonTypes(const nlohmann::json& j, const std::string& where, const std::string& file) {
  static const std::set<std::string> kStrings = {"name",      "uri",           "mimeType",
                                                 "generator", "version",       "minVersion",
                                                 "copyright", "interpolation", "path"};
  static const std::set<std::string> kUints = {
      "index",     "bufferView",    "buffer",     "source",     "sampler",
      "material",  "mesh",          "byteOffset", "byteLength", "byteStride",
      "count",     "componentType", "mode",       "texCoord",   "scene",
      "camera",    "skin",          "input",      "output",     "node",
      "magFilter", "minFilter",     "wrapS",      "wrapT",      "inverseBindMatrices"};
  static const std::set<std::string> kNumbers = {
      "strength", "metallicFactor", "roughnessFactor", "alphaCutoff", "yfov",
      "znear",    "zfar",           "aspectRatio",     "xmag",        "ymag"};
  static const std::set<std::string> kObjects = {"pbrMetallicRoughness",
                                                 "normalTexture",
                                                 "occlusionTexture",
                                                 "emissiveTexture",
                                                 "baseColorTexture",
                                                 "metallicRoughnessTexture",
                                                 "attributes",
                                                 "asset",
                                                 "extensions",
                                                 "sparse",
                                                 "values",
                                                 "perspective",
                                                 "orthographic"};
  static const std::set<std::string> kArrays = {"nodes",
                                                "children",
                                                "primitives",
                                                "meshes",
                                                "accessors",
                                                "bufferViews",
                                                "buffers",
                                                "materials",
                                                "textures",
                                                "images",
                                                "samplers",
                                                "scenes",
                                                "animations",
                                                "skins",
                                                "cameras",
                                                "targets",
                                                "weights",
                                                "matrix",
                                                "translation",
                                                "rotation",
                                                "min",
                                                "max",
                                                "baseColorFactor",
                                                "emissiveFactor",
                                                "extensionsUsed",
                                                "extensionsRequired",
                                                "channels",
                                                "joints"};
  auto bad = [&](const std::string& key, const char* expected) {
    return InvalidInput(file, "member '" + where + key + "' must be " + expected,
                        "fix or re-export the file");
  };
  if (j.is_array()) {
    for (size_t i = 0; i < j.size(); ++i) {
      if (j[i].is_object() || j[i].is_array()) {
        HW_RETURN_IF_ERROR(CheckJsonTypes(j[i], where + "[" + std::to_string(i) + "].", file));
      }
    }
    return Status::Ok();
  }
  if (!j.is_object()) return Status::Ok();
  const bool in_attributes =
      where.size() >= 11 && where.compare(where.size() - 11, 11, "attributes.") == 0;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const nlohmann::json& v = it.value();
    if (k == "extras") continue;  // free-form by definition
    if (in_attributes) {
      if (!v.is_number_unsigned()) return bad(k, "an accessor index (a non-negative integer)");
      continue;
    }
    if (kStrings.count(k) && !v.is_string()) return bad(k, "a string");
    if (kUints.count(k) && !v.is_number_unsigned() &&
        !(v.is_number_integer() && v.get<int64_t>() >= 0)) {
      return bad(k, "a non-negative integer");
    }
    if (kNumbers.count(k) && !v.is_number()) return bad(k, "a number");
    // bufferView.target is an integer, animation channel.target an object.
    if (k == "target" && !v.is_object() && !v.is_number_unsigned())
      return bad(k, "a non-negative integer or an object");
    // primitive.indices is an accessor index, sparse.indices an object.
    if (k == "indices" && !v.is_object() && !v.is_number_unsigned())
      return bad(k, "a non-negative integer or an object");
    if (k == "scale" && !v.is_number() && !v.is_array())
      return bad(k, "a number or an array of numbers");
    if (kObjects.count(k) && !v.is_object()) return bad(k, "an object");
    if (kArrays.count(k) && !v.is_array()) return bad(k, "an array");
    if (k == "extensions") {
      for (auto e = v.begin(); e != v.end(); ++e) {
        if (!e.value().is_object()) return bad(k + "." + e.key(), "an object");
      }
      continue;  // an extension's members follow its own schema
    }
    if (v.is_object() || v.is_array()) HW_RETURN_IF_ERROR(CheckJsonTypes(v, where + k + ".", file));
  }
  return Status::Ok();
}

// The JSON of a .gltf file or of a .glb's first chunk.
Status CheckFileJsonTypes(const fs::path& path, bool binary) {
  const std::string file = path.string();
  HW_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  std::string_view text = bytes;
  if (binary) {
    if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) {
      return InvalidInput(file, "is not a GLB file (no 'glTF' header)", "check the file");
    }
    uint32_t len = 0;
    std::memcpy(&len, bytes.data() + 12, 4);
    if (bytes.compare(16, 4, "JSON") != 0 || 20 + size_t(len) > bytes.size()) {
      return InvalidInput(file, "GLB JSON chunk is missing or truncated", "re-export the file");
    }
    text = std::string_view(bytes).substr(20, len);
  }
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InvalidInput(file, "is not valid JSON", "re-export the file");
  if (!j.is_object()) return InvalidInput(file, "top level is not a JSON object");
  return CheckJsonTypes(j, "", file);
}

std::string SkinName(const tinygltf::Model& model, int s) {
  const std::string& name = model.skins[s].name;
  return "skin " + std::to_string(s) + (name.empty() ? "" : " ('" + name + "')");
}

// The skins of the scene's skinned nodes (glTF 2.0 §3.7.3): every joint a node of the
// rendered scene, listed once; one finite, invertible inverse bind matrix per joint. Without
// inverseBindMatrices each is the identity, which puts the mesh where it was modelled only
// when the joints rest at the origin; otherwise the file is an error (the mesh would be
// drawn displaced by its joints).
Status ReadSkins(const Reader& rd, LoadedScene* scene) {
  const tinygltf::Model& model = rd.model;
  scene->skins.resize(model.skins.size());
  std::vector<bool> used(model.skins.size(), false);
  for (size_t n = 0; n < scene->nodes.size(); ++n) {
    const int s = model.nodes[n].skin;
    if (s < 0 || !scene->nodes[n].in_scene) continue;
    if (s >= static_cast<int>(model.skins.size())) {
      return rd.Error("node " + std::to_string(n) + " refers to skin " + std::to_string(s) +
                      ", which does not exist");
    }
    if (model.nodes[n].mesh < 0) {
      return rd.Error("node " + std::to_string(n) + " has a skin but no mesh",
                      "glTF requires a mesh on every node with a skin");
    }
    used[s] = true;
  }
  for (size_t s = 0; s < model.skins.size(); ++s) {
    if (!used[s]) continue;
    const tinygltf::Skin& gs = model.skins[s];
    const std::string what = SkinName(model, static_cast<int>(s));
    Skin& skin = scene->skins[s];
    skin.name = gs.name;
    if (gs.joints.empty()) return rd.Error(what + " has no joints");
    std::set<int> seen;
    for (const int j : gs.joints) {
      if (j < 0 || j >= static_cast<int>(scene->nodes.size())) {
        return rd.Error(what + " lists joint node " + std::to_string(j) + ", which does not exist");
      }
      if (!scene->nodes[j].in_scene) {
        return rd.Error(what + " lists joint node " + std::to_string(j) +
                            ", which is not in the rendered scene",
                        "a skin's joints must be nodes of the scene that uses it");
      }
      if (!seen.insert(j).second) {
        return rd.Error(what + " lists joint node " + std::to_string(j) + " twice");
      }
    }
    skin.joints = gs.joints;
    const size_t nj = gs.joints.size();
    if (gs.inverseBindMatrices >= 0) {
      const int acc = gs.inverseBindMatrices;
      if (acc >= static_cast<int>(model.accessors.size()) ||
          model.accessors[acc].componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
        return rd.Error(what + ": inverseBindMatrices must be an accessor of float MAT4");
      }
      HW_ASSIGN_OR_RETURN(std::vector<double> m,
                          rd.ReadAccessor(acc, TINYGLTF_TYPE_MAT4, what + " inverseBindMatrices"));
      if (m.size() != nj * 16) {
        return rd.Error(what + ": inverseBindMatrices holds " + std::to_string(m.size() / 16) +
                            " matrices for " + std::to_string(nj) + " joints",
                        "glTF requires one inverse bind matrix per joint; re-export the skin");
      }
      skin.inverse_bind.resize(nj);
      for (size_t j = 0; j < nj; ++j) {
        Eigen::Matrix4d& ib = skin.inverse_bind[j];
        for (int c = 0; c < 4; ++c)
          for (int r = 0; r < 4; ++r) ib(r, c) = m[j * 16 + c * 4 + r];  // column-major
        const double det = ib.block<3, 3>(0, 0).determinant();
        if (!ib.allFinite() || !(std::abs(det) > 1e-18)) {
          return rd.Error(what + ": the inverse bind matrix of joint " + std::to_string(j) +
                              " is not finite or not invertible",
                          "re-export the skin");
        }
      }
    } else {
      for (size_t j = 0; j < nj; ++j) {
        const Node& joint = scene->nodes[gs.joints[j]];
        if (!joint.world.isApprox(Eigen::Matrix4d::Identity(), 1e-6)) {
          return rd.Error(
              what + " has no inverseBindMatrices, so each is the identity, but joint '" +
                  joint.name + "' (node " + std::to_string(gs.joints[j]) +
                  ") does not rest at the origin: the mesh would be drawn moved by its joints",
              "export the skin with its inverse bind matrices (Blender's glTF exporter writes "
              "them)");
        }
      }
      skin.inverse_bind.assign(nj, Eigen::Matrix4d::Identity());
    }
  }
  return Status::Ok();
}

// JOINTS_n / WEIGHTS_n of every set n of a skinned primitive: unsigned byte or short joint
// indices within the skin's joints, float or normalised unsigned weights, non-negative and
// summing to 1 within 1 % (then normalised exactly).
Status ReadSkinAttributes(const Reader& rd, const tinygltf::Primitive& gp, int skin_index,
                          const Skin& skin, const std::string& what, Primitive* prim) {
  const tinygltf::Model& model = rd.model;
  const size_t nv = prim->num_vertices();
  int sets = 0;
  while (gp.attributes.count("JOINTS_" + std::to_string(sets)) ||
         gp.attributes.count("WEIGHTS_" + std::to_string(sets))) {
    ++sets;
  }
  for (const auto& [name, acc] : gp.attributes) {
    const bool j = name.rfind("JOINTS_", 0) == 0, w = name.rfind("WEIGHTS_", 0) == 0;
    if ((j || w) && std::atoi(name.c_str() + (j ? 7 : 8)) >= sets) {
      return rd.Error(what + " has " + name + " but not every set below it",
                      "glTF numbers JOINTS_n / WEIGHTS_n sets from 0 without gaps");
    }
  }
  if (sets == 0) {
    return rd.Error(what + " belongs to a node with " + SkinName(model, skin_index) +
                        " but has no JOINTS_0 / WEIGHTS_0",
                    "export the mesh with its vertex weights, or remove the node's skin");
  }
  prim->skin = skin_index;
  prim->influences = 4 * sets;
  prim->joints.assign(nv * prim->influences, 0);
  prim->weights.assign(nv * prim->influences, 0.0f);
  for (int k = 0; k < sets; ++k) {
    const std::string jn = "JOINTS_" + std::to_string(k), wn = "WEIGHTS_" + std::to_string(k);
    const auto j_it = gp.attributes.find(jn), w_it = gp.attributes.find(wn);
    if (j_it == gp.attributes.end() || w_it == gp.attributes.end()) {
      return rd.Error(what + " has " + (j_it == gp.attributes.end() ? wn : jn) + " without " +
                      (j_it == gp.attributes.end() ? jn : wn));
    }
    for (const int acc : {j_it->second, w_it->second}) {
      if (acc < 0 || acc >= static_cast<int>(model.accessors.size()))
        return rd.Error(what + ": skin attribute accessor " + std::to_string(acc) +
                        " does not exist");
    }
    const tinygltf::Accessor& ja = model.accessors[j_it->second];
    const tinygltf::Accessor& wa = model.accessors[w_it->second];
    if (ja.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        ja.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
      return rd.Error(what + ": " + jn + " must be unsigned bytes or shorts");
    }
    if (wa.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT &&
        !((wa.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
           wa.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) &&
          wa.normalized)) {
      return rd.Error(what + ": " + wn + " must be floats or normalised unsigned bytes or shorts");
    }
    HW_ASSIGN_OR_RETURN(std::vector<double> jv,
                        rd.ReadAccessor(j_it->second, TINYGLTF_TYPE_VEC4, what + " " + jn));
    HW_ASSIGN_OR_RETURN(std::vector<double> wv,
                        rd.ReadAccessor(w_it->second, TINYGLTF_TYPE_VEC4, what + " " + wn));
    if (jv.size() != nv * 4 || wv.size() != nv * 4)
      return rd.Error(what + ": " + jn + ", " + wn + " and POSITION have different counts");
    for (size_t v = 0; v < nv; ++v) {
      for (int c = 0; c < 4; ++c) {
        const double joint = jv[v * 4 + c], weight = wv[v * 4 + c];
        if (!std::isfinite(weight) || weight < 0) {
          return rd.Error(what + ": vertex " + std::to_string(v) + " has a negative or " +
                          "non-finite weight in " + wn);
        }
        if (joint >= static_cast<double>(skin.joints.size())) {
          return rd.Error(what + ": vertex " + std::to_string(v) + " has joint index " +
                              std::to_string(static_cast<int64_t>(joint)) + " in " + jn +
                              ", out of range: " + SkinName(model, skin_index) + " has " +
                              std::to_string(skin.joints.size()) + " joints",
                          "re-export the skin with the mesh");
        }
        prim->joints[v * prim->influences + k * 4 + c] = static_cast<uint16_t>(joint);
        prim->weights[v * prim->influences + k * 4 + c] = static_cast<float>(weight);
      }
    }
  }
  for (size_t v = 0; v < nv; ++v) {
    float* w = &prim->weights[v * prim->influences];
    double sum = 0;
    for (int c = 0; c < prim->influences; ++c) sum += w[c];
    if (!(std::abs(sum - 1.0) <= 0.01)) {
      return rd.Error(what + ": the weights of vertex " + std::to_string(v) + " sum to " +
                          std::to_string(sum) + ", not 1",
                      "normalise the weights in the modelling tool (Blender: Weights > "
                      "Normalize All) and re-export");
    }
    for (int c = 0; c < prim->influences; ++c) w[c] = static_cast<float>(w[c] / sum);
  }
  return Status::Ok();
}

// A primitive's morph targets (POSITION and NORMAL displacements; other attributes are not
// morphed, with a warning) and the file's default weights: the node's, else the mesh's,
// else 0 (glTF 2.0 §3.7.2.2), applied.
Status ReadMorphTargets(const Reader& rd, const tinygltf::Node& node, const tinygltf::Mesh& mesh,
                        const tinygltf::Primitive& gp, const std::string& what, Primitive* prim) {
  if (gp.targets.empty()) return Status::Ok();
  const size_t nv = prim->num_vertices();
  for (size_t t = 0; t < gp.targets.size(); ++t) {
    MorphTarget target;
    for (const auto& [name, acc] : gp.targets[t]) {
      const std::string tw = what + " morph target " + std::to_string(t) + " " + name;
      if (name != "POSITION" && name != "NORMAL") {
        if (name != "TANGENT")
          LogWarning(rd.file + ": " + tw + " is not morphed (only POSITION and NORMAL are)");
        continue;
      }
      HW_ASSIGN_OR_RETURN(std::vector<double> d, rd.ReadAccessor(acc, TINYGLTF_TYPE_VEC3, tw));
      if (d.size() != nv * 3) return rd.Error(tw + " and POSITION have different counts");
      std::vector<float>& out = name == "POSITION" ? target.positions : target.normals;
      out.resize(d.size());
      for (size_t i = 0; i < d.size(); ++i) {
        if (!std::isfinite(d[i])) return rd.Error(tw + " has a non-finite value");
        out[i] = static_cast<float>(d[i]);
      }
    }
    prim->targets.push_back(std::move(target));
  }
  const std::vector<double>& defaults = !node.weights.empty() ? node.weights : mesh.weights;
  std::vector<double> weights(gp.targets.size(), 0.0);
  if (!defaults.empty()) {
    if (defaults.size() != gp.targets.size()) {
      return rd.Error(what + " has " + std::to_string(gp.targets.size()) +
                      " morph targets but its " + (node.weights.empty() ? "mesh" : "node") +
                      " gives " + std::to_string(defaults.size()) + " weights");
    }
    weights = defaults;
  }
  prim->base_positions = prim->positions;
  prim->base_normals = prim->normals;
  ApplyMorphWeights(weights, prim);
  return Status::Ok();
}

}  // namespace

int LoadedScene::FindNode(const std::string& name) const {
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].name == name) return static_cast<int>(i);
  return -1;
}

bool LoadedScene::IsUnder(int node, int ancestor) const {
  for (int n = node, guard = 0; n >= 0 && guard <= static_cast<int>(nodes.size());
       n = nodes[n].parent, ++guard) {
    if (n == ancestor) return true;
  }
  return false;
}

Result<Texture> LoadTextureFile(const fs::path& path) {
  HW_RETURN_IF_ERROR(CheckReadableFile(path));
  auto in = OIIO::ImageInput::open(path.string());
  if (!in)
    return InvalidInput(path.string(), "cannot decode the image: " + OIIO::geterror(),
                        "use a PNG or JPEG file");
  const OIIO::ImageSpec& spec = in->spec();
  const int w = spec.width, h = spec.height, ch = spec.nchannels;
  // Before the buffer: the header's size against the image cap (core/limits.h).
  if (w < 1 || h < 1 || ch < 1 || ch > 4 || int64_t{w} * h > limits::kMaxTexturePixels) {
    return InvalidInput(path.string(),
                        "image of " + std::to_string(w) + "x" + std::to_string(h) + "x" +
                            std::to_string(ch) + " is outside 1 to " +
                            std::to_string(limits::kMaxTexturePixels) +
                            " pixels of 1 to 4 channels",
                        "resize the texture");
  }
  std::vector<unsigned char> pixels(size_t(w) * h * ch);
  const bool ok = in->read_image(0, 0, 0, ch, OIIO::TypeDesc::UINT8, pixels.data());
  in->close();
  if (!ok)
    return InvalidInput(path.string(), "cannot read the image's pixels", "re-export the image");
  return TextureFromPixels(pixels.data(), w, h, ch, 8, path.filename().string(), path.string());
}

// tinygltf's file reader for buffers and images, held to the model's folder: a URI such as
// "../../../../etc/passwd" is refused before anything is opened. A file elsewhere can be
// used by linking it into the folder (the user's explicit choice).
namespace {

struct ModelFolder {
  fs::path dir;         // absolute, normalised
  std::string refused;  // the first URI path refused
};

bool ReadInsideModelFolder(std::vector<unsigned char>* out, std::string* err,
                           const std::string& filepath, void* user_data) {
  auto* folder = static_cast<ModelFolder*>(user_data);
  const fs::path p = fs::absolute(fs::path(filepath)).lexically_normal();
  const fs::path rel = p.lexically_relative(folder->dir);
  if (rel.empty() || *rel.begin() == "..") {
    if (folder->refused.empty()) folder->refused = filepath;
    if (err != nullptr) *err += "'" + filepath + "' is outside the model's folder\n";
    return false;
  }
  return tinygltf::ReadWholeFile(out, err, filepath, nullptr);
}

}  // namespace

Result<LoadedScene> LoadGltf(const fs::path& path) {
  const std::string file = path.string();
  HW_RETURN_IF_ERROR(CheckReadableFile(path));
  tinygltf::Model model;
  tinygltf::TinyGLTF loader;
  ModelFolder folder{fs::absolute(path).parent_path().lexically_normal(), {}};
  loader.SetFsCallbacks(tinygltf::FsCallbacks{&tinygltf::FileExists, &tinygltf::ExpandFilePath,
                                              &ReadInsideModelFolder, &tinygltf::WriteWholeFile,
                                              &folder});
  std::string err, warn;
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".glb" || ext == ".gltf") HW_RETURN_IF_ERROR(CheckFileJsonTypes(path, ext == ".glb"));
  bool ok;
  if (ext == ".glb") {
    ok = loader.LoadBinaryFromFile(&model, &err, &warn, file);
  } else if (ext == ".gltf") {
    ok = loader.LoadASCIIFromFile(&model, &err, &warn, file);
  } else {
    return Unsupported(file, "is neither .gltf nor .glb", "convert the model to glTF 2.0");
  }
  auto trim = [](std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    for (char& c : s)
      if (c == '\n') c = ';';
    return s;
  };
  if (!folder.refused.empty()) {
    return InvalidInput(file,
                        "a buffer or image URI resolves to " + folder.refused +
                            ", outside the model's folder " + folder.dir.string(),
                        "copy the file next to the model (or link it into the model's folder)");
  }
  if (!ok) {
    return InvalidInput(
        file, "glTF parse failed: " + trim(err.empty() ? warn : err),
        "check that the file and every buffer and image it names exist and are valid glTF 2.0");
  }
  if (!warn.empty()) LogWarning(file + ": " + trim(warn));
  HW_RETURN_IF_ERROR(CheckExtensions(model, file));
  Reader rd{model, file};

  LoadedScene scene;
  scene.path = path;
  scene.nodes.resize(model.nodes.size());
  for (size_t i = 0; i < model.nodes.size(); ++i) scene.nodes[i].name = model.nodes[i].name;

  if (model.scenes.empty()) {
    return InvalidInput(file, "has no scene, so there is nothing to render",
                        "add a scene listing the root nodes");
  }
  int scene_index = model.defaultScene >= 0 ? model.defaultScene : 0;
  if (scene_index >= static_cast<int>(model.scenes.size())) {
    return InvalidInput(file,
                        "the default scene " + std::to_string(scene_index) + " does not exist");
  }
  const tinygltf::Scene& gscene = model.scenes[scene_index];
  if (gscene.nodes.empty()) {
    return InvalidInput(file, "scene " + std::to_string(scene_index) +
                                  " has no nodes, so there is nothing to render");
  }

  // Materials, and the textures they use: decoded once per use (colour or data).
  std::map<std::pair<int, bool>, int> texture_slot;  // (texture, sRGB) -> scene.textures
  auto use_texture = [&](int tex, int texcoord, bool srgb, size_t m,
                         const char* what) -> Result<int> {
    if (tex < 0) return -1;
    if (tex >= static_cast<int>(model.textures.size())) {
      return rd.Error("material " + std::to_string(m) + " refers to texture " +
                      std::to_string(tex) + " for its " + what + ", which does not exist");
    }
    if (texcoord < 0 || texcoord > 7) {
      return rd.Error("material " + std::to_string(m) + ": " + what + " texCoord " +
                      std::to_string(texcoord) + " is out of range");
    }
    auto found = texture_slot.find({tex, srgb});
    if (found != texture_slot.end()) return found->second;
    const auto& gt = model.textures[tex];
    if (gt.source < 0 || gt.source >= static_cast<int>(model.images.size())) {
      return rd.Error("texture " + std::to_string(tex) + " has no valid image source");
    }
    const auto& img = model.images[gt.source];
    const std::string src = img.uri.empty() ? ("image " + std::to_string(gt.source)) : img.uri;
    if (img.image.size() < size_t(img.width) * img.height * img.component * (img.bits / 8)) {
      return rd.Error("image '" + src + "' has fewer pixels than its size says");
    }
    HW_ASSIGN_OR_RETURN(Texture t, TextureFromPixels(img.image.data(), img.width, img.height,
                                                     img.component, img.bits, src, file, srgb));
    if (gt.sampler >= 0 && gt.sampler < static_cast<int>(model.samplers.size())) {
      const auto& sampler = model.samplers[gt.sampler];
      t.wrap_s = ToWrap(sampler.wrapS);
      t.wrap_t = ToWrap(sampler.wrapT);
      t.nearest = sampler.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
      t.mipmaps = sampler.minFilter != TINYGLTF_TEXTURE_FILTER_NEAREST &&
                  sampler.minFilter != TINYGLTF_TEXTURE_FILTER_LINEAR;
    }
    const int slot = static_cast<int>(scene.textures.size());
    scene.textures.push_back(std::move(t));
    texture_slot[{tex, srgb}] = slot;
    return slot;
  };
  for (size_t m = 0; m < model.materials.size(); ++m) {
    const auto& gm = model.materials[m];
    Material mat;
    mat.name = gm.name;
    const auto& pbr = gm.pbrMetallicRoughness;
    if (pbr.baseColorFactor.size() == 4)
      mat.base_color =
          Eigen::Vector4f(float(pbr.baseColorFactor[0]), float(pbr.baseColorFactor[1]),
                          float(pbr.baseColorFactor[2]), float(pbr.baseColorFactor[3]));
    mat.metallic = static_cast<float>(pbr.metallicFactor);
    mat.roughness = static_cast<float>(pbr.roughnessFactor);
    HW_ASSIGN_OR_RETURN(mat.base_color_texture,
                        use_texture(pbr.baseColorTexture.index, pbr.baseColorTexture.texCoord,
                                    /*srgb=*/true, m, "base colour"));
    mat.base_color_texcoord = pbr.baseColorTexture.texCoord;
    HW_ASSIGN_OR_RETURN(
        mat.metallic_roughness_texture,
        use_texture(pbr.metallicRoughnessTexture.index, pbr.metallicRoughnessTexture.texCoord,
                    false, m, "metallic-roughness"));
    mat.metallic_roughness_texcoord = pbr.metallicRoughnessTexture.texCoord;
    HW_ASSIGN_OR_RETURN(
        mat.normal_texture,
        use_texture(gm.normalTexture.index, gm.normalTexture.texCoord, false, m, "normal map"));
    mat.normal_texcoord = gm.normalTexture.texCoord;
    mat.normal_scale = static_cast<float>(gm.normalTexture.scale);
    mat.alpha_cutoff = static_cast<float>(gm.alphaCutoff);
    if (gm.alphaMode == "MASK") {
      mat.alpha_mode = AlphaMode::kMask;
      if (!(gm.alphaCutoff >= 0))
        return rd.Error("material " + std::to_string(m) + " has alphaCutoff " +
                            std::to_string(gm.alphaCutoff) + ", below 0",
                        "set alphaCutoff to a value >= 0 (glTF's default is 0.5)");
    } else if (gm.alphaMode == "BLEND") {
      mat.alpha_mode = AlphaMode::kBlend;
      LogWarning(file + ": material " + std::to_string(m) + " ('" + gm.name +
                 "') has alphaMode BLEND, which this renderer draws opaque (alpha blending is "
                 "not implemented; alphaMode MASK is)");
    } else if (!gm.alphaMode.empty() && gm.alphaMode != "OPAQUE") {
      return rd.Error("material " + std::to_string(m) + " has alphaMode '" + gm.alphaMode +
                      "'; glTF allows OPAQUE, MASK and BLEND");
    }
    scene.materials.push_back(mat);
  }

  // Node hierarchy: depth-first with explicit colours so cycles and shared children are caught.
  std::vector<int> state(model.nodes.size(), 0);  // 0 unvisited, 1 on the stack, 2 done
  std::vector<Eigen::Matrix4d> world(model.nodes.size(), Eigen::Matrix4d::Identity());
  std::vector<int> order;
  for (int root : gscene.nodes) {
    if (root < 0 || root >= static_cast<int>(model.nodes.size())) {
      return rd.Error("scene " + std::to_string(scene_index) + " lists node " +
                      std::to_string(root) + ", which does not exist");
    }
  }
  // Iterative DFS that detects back edges: a node reached twice is a cycle or a shared child.
  std::vector<std::pair<int, size_t>> dfs;  // node, next child index
  for (int root : gscene.nodes) {
    if (state[root] != 0) {
      return rd.Error("node " + std::to_string(root) + " is reached twice from the scene's roots",
                      "a glTF node may have only one parent and the hierarchy must be a forest");
    }
    state[root] = 1;
    scene.nodes[root].parent = -1;
    world[root] = NodeLocalMatrix(model.nodes[root]);
    scene.nodes[root].local = world[root];
    dfs.push_back({root, 0});
    while (!dfs.empty()) {
      auto& [n, next] = dfs.back();
      const auto& children = model.nodes[n].children;
      if (next == 0) order.push_back(n);
      if (next < children.size()) {
        const int c = children[next++];
        if (c < 0 || c >= static_cast<int>(model.nodes.size())) {
          return rd.Error("node " + std::to_string(n) + " has child " + std::to_string(c) +
                          ", which does not exist");
        }
        if (state[c] == 1) {
          return rd.Error("the node hierarchy has a cycle (node " + std::to_string(n) +
                              " -> node " + std::to_string(c) + ", an ancestor)",
                          "a glTF node hierarchy must be a forest");
        }
        if (state[c] == 2) {
          return rd.Error("node " + std::to_string(c) + " has more than one parent",
                          "a glTF node may have only one parent");
        }
        state[c] = 1;
        scene.nodes[c].parent = n;
        scene.nodes[c].local = NodeLocalMatrix(model.nodes[c]);
        world[c] = world[n] * scene.nodes[c].local;
        dfs.push_back({c, 0});
      } else {
        state[n] = 2;
        dfs.pop_back();
      }
    }
  }

  for (int n : order) {
    Node& node = scene.nodes[n];
    node.in_scene = true;
    node.world = world[n];
    node.mesh = model.nodes[n].mesh;
    node.skin = model.nodes[n].skin;
  }
  for (const auto& mesh : model.meshes) scene.mesh_names.push_back(mesh.name);
  HW_RETURN_IF_ERROR(ReadSkins(rd, &scene));

  // Primitives of every reached node with a mesh.
  for (int n : order) {
    const tinygltf::Node& gn = model.nodes[n];
    if (!world[n].allFinite())
      return rd.Error("node " + std::to_string(n) + " has a non-finite transform");
    if (gn.mesh < 0) continue;
    if (gn.mesh >= static_cast<int>(model.meshes.size())) {
      return rd.Error("node " + std::to_string(n) + " refers to mesh " + std::to_string(gn.mesh) +
                      ", which does not exist");
    }
    const tinygltf::Mesh& mesh = model.meshes[gn.mesh];
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      const tinygltf::Primitive& gp = mesh.primitives[pi];
      const std::string what =
          "mesh " + std::to_string(gn.mesh) + " primitive " + std::to_string(pi);
      if (gp.mode == TINYGLTF_MODE_POINTS || gp.mode == TINYGLTF_MODE_LINE ||
          gp.mode == TINYGLTF_MODE_LINE_LOOP || gp.mode == TINYGLTF_MODE_LINE_STRIP) {
        LogWarning(file + ": " + what + " is made of points or lines (mode " +
                   std::to_string(gp.mode) + "); skipped, only triangles are rendered");
        continue;
      }
      if (gp.mode != TINYGLTF_MODE_TRIANGLES && gp.mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
          gp.mode != TINYGLTF_MODE_TRIANGLE_FAN) {
        return rd.Error(what + ": unknown primitive mode " + std::to_string(gp.mode));
      }
      auto pos_it = gp.attributes.find("POSITION");
      if (pos_it == gp.attributes.end()) return rd.Error(what + " has no POSITION attribute");
      if (pos_it->second < 0 || pos_it->second >= static_cast<int>(model.accessors.size())) {
        return rd.Error(what + ": POSITION accessor " + std::to_string(pos_it->second) +
                        " does not exist");
      }
      if (model.accessors[pos_it->second].componentType != TINYGLTF_COMPONENT_TYPE_FLOAT) {
        return rd.Error(what + ": POSITION must be float (KHR_mesh_quantization is not supported)");
      }
      HW_ASSIGN_OR_RETURN(std::vector<double> pos,
                          rd.ReadAccessor(pos_it->second, TINYGLTF_TYPE_VEC3, what + " POSITION"));
      const size_t nv = pos.size() / 3;
      Primitive prim;
      prim.node = n;
      prim.mesh = gn.mesh;
      prim.mesh_primitive = static_cast<int>(pi);
      prim.world = world[n];
      prim.positions.resize(pos.size());
      for (size_t i = 0; i < pos.size(); ++i) {
        if (!std::isfinite(pos[i]) || std::abs(pos[i]) > 1e18) {
          return rd.Error(what + ": vertex " + std::to_string(i / 3) +
                              " has a non-finite position (" + std::to_string(pos[i]) + ")",
                          "repair the mesh in a modelling tool");
        }
        prim.positions[i] = static_cast<float>(pos[i]);
      }
      // Indices (or the implicit 0..n-1), then strips and fans to lists.
      std::vector<uint32_t> raw;
      if (gp.indices >= 0) {
        if (gp.indices >= static_cast<int>(model.accessors.size())) {
          return rd.Error(what + ": index accessor " + std::to_string(gp.indices) +
                          " does not exist");
        }
        const int ct = model.accessors[gp.indices].componentType;
        if (ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
            ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            ct != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
          return rd.Error(what +
                          ": indices must be unsigned bytes, shorts or ints (component type " +
                          std::to_string(ct) + ")");
        }
        HW_ASSIGN_OR_RETURN(std::vector<double> idx,
                            rd.ReadAccessor(gp.indices, TINYGLTF_TYPE_SCALAR, what + " indices"));
        raw.resize(idx.size());
        for (size_t i = 0; i < idx.size(); ++i) {
          if (idx[i] >= static_cast<double>(nv)) {
            return rd.Error(what + ": index " + std::to_string(static_cast<uint64_t>(idx[i])) +
                                " at position " + std::to_string(i) + " is out of range (" +
                                std::to_string(nv) + " vertices)",
                            "repair or re-export the mesh");
          }
          raw[i] = static_cast<uint32_t>(idx[i]);
        }
      } else {
        raw.resize(nv);
        for (size_t i = 0; i < nv; ++i) raw[i] = static_cast<uint32_t>(i);
      }
      if (gp.mode == TINYGLTF_MODE_TRIANGLES) {
        if (raw.size() % 3 != 0) {
          LogWarning(file + ": " + what + " has " + std::to_string(raw.size()) +
                     " indices, not a multiple of 3; the rest is dropped");
        }
        prim.indices.assign(raw.begin(), raw.begin() + (raw.size() / 3) * 3);
      } else if (gp.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (size_t i = 2; i < raw.size(); ++i) {
          // Every other triangle is flipped so all keep the strip's winding.
          if (i % 2 == 0)
            prim.indices.insert(prim.indices.end(), {raw[i - 2], raw[i - 1], raw[i]});
          else
            prim.indices.insert(prim.indices.end(), {raw[i - 1], raw[i - 2], raw[i]});
        }
      } else {
        for (size_t i = 2; i < raw.size(); ++i)
          prim.indices.insert(prim.indices.end(), {raw[0], raw[i - 1], raw[i]});
      }
      // Normals.
      auto nrm_it = gp.attributes.find("NORMAL");
      bool need_normals = true;
      if (nrm_it != gp.attributes.end()) {
        HW_ASSIGN_OR_RETURN(std::vector<double> nrm,
                            rd.ReadAccessor(nrm_it->second, TINYGLTF_TYPE_VEC3, what + " NORMAL"));
        if (nrm.size() != pos.size())
          return rd.Error(what + ": NORMAL and POSITION have different counts");
        bool usable = true;
        prim.normals.resize(nrm.size());
        for (size_t i = 0; i < nv && usable; ++i) {
          Eigen::Vector3d v(nrm[i * 3], nrm[i * 3 + 1], nrm[i * 3 + 2]);
          const double len = v.norm();
          if (!std::isfinite(len) || len < 0.5 || len > 1.5) {
            usable = false;
            break;
          }
          v /= len;
          for (int c = 0; c < 3; ++c) prim.normals[i * 3 + c] = static_cast<float>(v[c]);
        }
        if (usable) {
          need_normals = false;
        } else {
          LogWarning(file + ": " + what +
                     " has unusable normals (zero, non-unit or non-finite); smooth normals are "
                     "computed instead");
        }
      }
      if (need_normals) ComputeNormals(prim);
      prim.normals_computed = need_normals;
      HW_RETURN_IF_ERROR(ReadMorphTargets(rd, gn, mesh, gp, what, &prim));
      if (gn.skin >= 0) {
        HW_RETURN_IF_ERROR(ReadSkinAttributes(rd, gp, gn.skin, scene.skins[gn.skin], what, &prim));
      } else if (gp.attributes.count("JOINTS_0")) {
        LogWarning(file + ": " + what + " has JOINTS_0 but node " + std::to_string(n) +
                   " has no skin; it is drawn unskinned");
      }
      // Texture coordinate sets TEXCOORD_0, 1, ... (a material's texCoord picks one).
      for (int set = 0;; ++set) {
        const std::string name = "TEXCOORD_" + std::to_string(set);
        auto uv_it = gp.attributes.find(name);
        if (uv_it == gp.attributes.end()) break;
        HW_ASSIGN_OR_RETURN(std::vector<double> uv,
                            rd.ReadAccessor(uv_it->second, TINYGLTF_TYPE_VEC2, what + " " + name));
        if (uv.size() != nv * 2)
          return rd.Error(what + ": " + name + " and POSITION have different counts");
        std::vector<float>& out = prim.texcoords.emplace_back(uv.size());
        for (size_t i = 0; i < uv.size(); ++i) {
          if (!std::isfinite(uv[i]))
            return rd.Error(what + ": " + name + " has a non-finite value");
          out[i] = static_cast<float>(uv[i]);
        }
      }
      if (!prim.texcoords.empty()) prim.uvs = prim.texcoords[0];
      if (gp.material >= static_cast<int>(scene.materials.size())) {
        return rd.Error(what + " refers to material " + std::to_string(gp.material) +
                        ", which does not exist");
      }
      prim.material = gp.material;
      if (gp.material >= 0) {
        const Material& mat = scene.materials[gp.material];
        const std::pair<int, int> maps[] = {
            {mat.base_color_texture, mat.base_color_texcoord},
            {mat.metallic_roughness_texture, mat.metallic_roughness_texcoord},
            {mat.normal_texture, mat.normal_texcoord}};
        for (const auto& [tex, set] : maps) {
          if (tex >= 0 && set >= static_cast<int>(prim.texcoords.size())) {
            LogWarning(file + ": " + what + " has no TEXCOORD_" + std::to_string(set) +
                       ", which its material's texture reads; the texture is not drawn there");
          }
        }
      }
      if (prim.indices.empty()) {
        LogWarning(file + ": " + what + " has no triangles; skipped");
        continue;
      }
      scene.primitives.push_back(std::move(prim));
    }
  }
  if (scene.primitives.empty()) {
    return InvalidInput(file, "the default scene has no triangles to render",
                        "check that the scene's nodes have meshes");
  }
  return scene;
}

Status WriteGltf(const fs::path& path, const std::vector<MeshToWrite>& meshes,
                 const std::string& generator) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = generator;
  tinygltf::Buffer buffer;
  auto append = [&buffer](const void* data, size_t bytes) {
    while (buffer.data.size() % 4) buffer.data.push_back(0);
    const size_t off = buffer.data.size();
    const auto* p = static_cast<const uint8_t*>(data);
    buffer.data.insert(buffer.data.end(), p, p + bytes);
    return off;
  };
  tinygltf::Scene scene;
  for (size_t i = 0; i < meshes.size(); ++i) {
    const MeshToWrite& m = meshes[i];
    HW_CHECK(m.positions.size() == m.normals.size() && m.positions.size() % 3 == 0);
    const size_t nv = m.positions.size() / 3;
    auto add_view = [&](const void* data, size_t bytes, int target) {
      tinygltf::BufferView v;
      v.buffer = 0;
      v.byteOffset = append(data, bytes);
      v.byteLength = bytes;
      v.target = target;
      model.bufferViews.push_back(v);
      return static_cast<int>(model.bufferViews.size() - 1);
    };
    tinygltf::Accessor pos;
    pos.bufferView =
        add_view(m.positions.data(), m.positions.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
    pos.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    pos.type = TINYGLTF_TYPE_VEC3;
    pos.count = nv;
    pos.minValues = {1e30, 1e30, 1e30};
    pos.maxValues = {-1e30, -1e30, -1e30};
    for (size_t v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c) {
        pos.minValues[c] = std::min(pos.minValues[c], double(m.positions[v * 3 + c]));
        pos.maxValues[c] = std::max(pos.maxValues[c], double(m.positions[v * 3 + c]));
      }
    model.accessors.push_back(pos);
    const int pos_acc = static_cast<int>(model.accessors.size() - 1);
    tinygltf::Accessor nrm;
    nrm.bufferView = add_view(m.normals.data(), m.normals.size() * 4, TINYGLTF_TARGET_ARRAY_BUFFER);
    nrm.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    nrm.type = TINYGLTF_TYPE_VEC3;
    nrm.count = nv;
    model.accessors.push_back(nrm);
    const int nrm_acc = static_cast<int>(model.accessors.size() - 1);
    tinygltf::Accessor idx;
    if (nv < 65536) {  // 16-bit indices when they suffice: half the size
      std::vector<uint16_t> small(m.indices.begin(), m.indices.end());
      idx.bufferView =
          add_view(small.data(), small.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
      idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    } else {
      idx.bufferView =
          add_view(m.indices.data(), m.indices.size() * 4, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
      idx.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    }
    idx.type = TINYGLTF_TYPE_SCALAR;
    idx.count = m.indices.size();
    model.accessors.push_back(idx);
    const int idx_acc = static_cast<int>(model.accessors.size() - 1);

    tinygltf::Material mat;
    mat.name = m.name + "_material";
    mat.pbrMetallicRoughness.baseColorFactor = {m.base_color[0], m.base_color[1], m.base_color[2],
                                                m.base_color[3]};
    mat.pbrMetallicRoughness.metallicFactor = 0.0;
    mat.pbrMetallicRoughness.roughnessFactor = m.roughness;
    model.materials.push_back(mat);

    tinygltf::Primitive prim;
    prim.attributes["POSITION"] = pos_acc;
    prim.attributes["NORMAL"] = nrm_acc;
    prim.indices = idx_acc;
    prim.material = static_cast<int>(model.materials.size() - 1);
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Mesh mesh;
    mesh.name = m.name;
    mesh.primitives.push_back(prim);
    model.meshes.push_back(mesh);

    tinygltf::Node node;
    node.name = m.name;
    node.mesh = static_cast<int>(model.meshes.size() - 1);
    if (m.translation.squaredNorm() > 0)
      node.translation = {m.translation[0], m.translation[1], m.translation[2]};
    model.nodes.push_back(node);
  }
  for (size_t i = 0; i < meshes.size(); ++i) {
    if (meshes[i].parent.empty()) {
      scene.nodes.push_back(static_cast<int>(i));
      continue;
    }
    int parent = -1;
    for (size_t j = 0; j < meshes.size(); ++j)
      if (meshes[j].name == meshes[i].parent) parent = static_cast<int>(j);
    if (parent < 0 || parent == static_cast<int>(i)) {
      return InvalidInput(path.string(), "mesh '" + meshes[i].name + "' names parent '" +
                                             meshes[i].parent + "', which is not written");
    }
    model.nodes[parent].children.push_back(static_cast<int>(i));
  }
  model.buffers.push_back(buffer);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  const bool binary = path.extension() == ".glb";
  tinygltf::TinyGLTF writer;
  const fs::path part = PartPath(path);
  std::error_code ec;
  fs::create_directories(path.parent_path().empty() ? fs::path(".") : path.parent_path(), ec);
  if (!writer.WriteGltfSceneToFile(&model, part.string(), /*embedImages=*/true,
                                   /*embedBuffers=*/true,
                                   /*prettyPrint=*/!binary, binary)) {
    fs::remove(part, ec);
    return IoError(path.string(), "writing the glTF file failed", "check the folder is writable");
  }
  fs::rename(part, path, ec);
  if (ec) return IoError(path.string(), "cannot rename the finished file: " + ec.message());
  return Status::Ok();
}

}  // namespace headwarp::render
