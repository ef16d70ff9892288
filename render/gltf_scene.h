// glTF 2.0 loading (tinygltf behind one narrow, validating reader) into flat triangle data.
//
// Reads `.gltf` + `.bin`, embedded base64 buffers and `.glb`. Stages:
//   parse (tinygltf) -> pick the default scene (`scene`, else scenes[0]) -> walk the node
//   hierarchy (TRS or `matrix`; cycles and shared children are errors) -> for every mesh
//   primitive: read accessors (byteStride, normalised integers, sparse accessors densified,
//   every range checked against its buffer), convert strips and fans to triangle lists, skip
//   points and lines with a warning, check indices and finite positions, compute smooth
//   normals when missing (or unusable, with a warning) -> morph targets (deltas kept, the
//   file's default weights applied: node.weights, else mesh.weights, else 0) -> skins
//   (JOINTS_n / WEIGHTS_n of every set, weights normalised; inverse bind matrices; checked:
//   render/skin.h) -> materials (base colour factor, base colour texture in sRGB with its
//   sampler's wrap modes and filter, normal and metallic-roughness maps, each with its
//   TEXCOORD_n set; alpha modes) -> textures decoded (colour to linear RGB, data maps raw).
// Positions stay in the primitive's local frame; `world` places them (column vectors). A
// skinned primitive ignores `world` (glTF 2.0 §3.7.3.3): its joints place it (render/skin.h).
// Files must not require extensions this reader does not implement (an error says which).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"

namespace headwarp::render {

enum class WrapMode { kRepeat, kClampToEdge, kMirroredRepeat };

struct Texture {
  int width = 0;
  int height = 0;
  // Row-major, top row first, 4 codes per texel (RGBA): the image's 8-bit codes in `codes8`,
  // or a 16-bit image's in `codes16`; grey images repeat their channel, and alpha is the top
  // code where the image has none. Kept as codes (a quarter of float RGB's memory for 8 bits)
  // and turned into values by the tables below, so a texel's value is the same float a
  // decode to float RGB gives.
  std::vector<uint8_t> codes8;
  std::vector<uint16_t> codes16;
  // Code -> value: linear RGB for colour (sRGB decoded), the raw channel value in [0, 1] for
  // data maps (normal, metallic-roughness), as the spec says of each; alpha is always raw.
  std::vector<float> color_of_code, alpha_of_code;
  bool has_alpha = false;  // the image has an alpha channel
  WrapMode wrap_s = WrapMode::kRepeat;
  WrapMode wrap_t = WrapMode::kRepeat;
  bool nearest = false;  // the sampler's magFilter is NEAREST (else bilinear)
  // The sampler's minFilter is a *_MIPMAP_* mode or absent (the spec leaves it to the
  // renderer): minified lookups filter through `mips` (trilinear); NEAREST or LINEAR: not.
  bool mipmaps = true;
  // Levels 1, 2, ...: each half the one before (at least 1 texel), box-filtered in value
  // space and stored as the nearest codes, down to 1x1 (shading.h BuildMipLevels).
  struct Level {
    int width = 0, height = 0;
    std::vector<uint8_t> codes8;
    std::vector<uint16_t> codes16;
  };
  std::vector<Level> mips;
  std::string source;  // image name or uri, for messages

  // Texel i's (x + y * width) linear RGB and alpha.
  Eigen::Vector4f Texel(size_t i) const {
    if (!codes8.empty()) {
      const uint8_t* c = &codes8[i * 4];
      return {color_of_code[c[0]], color_of_code[c[1]], color_of_code[c[2]], alpha_of_code[c[3]]};
    }
    const uint16_t* c = &codes16[i * 4];
    return {color_of_code[c[0]], color_of_code[c[1]], color_of_code[c[2]], alpha_of_code[c[3]]};
  }
  // Mirrors the rows (a texture whose v runs upwards).
  void FlipRows();
};

// glTF alpha modes. MASK cuts out hits below alpha_cutoff (embree_scene.h AlphaCutout);
// BLEND is drawn opaque, with a warning on load.
enum class AlphaMode { kOpaque, kMask, kBlend };

struct Material {
  std::string name;
  Eigen::Vector4f base_color{1, 1, 1, 1};  // linear RGBA factor
  int base_color_texture = -1;             // index into LoadedScene::textures, or -1
  int base_color_texcoord = 0;             // the TEXCOORD_n set it reads
  float metallic = 1.0f;
  float roughness = 1.0f;
  // Metal-rough map: roughness in G, metalness in B, multiplying the factors.
  int metallic_roughness_texture = -1;
  int metallic_roughness_texcoord = 0;
  // Tangent-space normal map (RGB -> [-1, 1]^3, xy scaled by `normal_scale`).
  int normal_texture = -1;
  int normal_texcoord = 0;
  float normal_scale = 1.0f;
  AlphaMode alpha_mode = AlphaMode::kOpaque;
  float alpha_cutoff = 0.5f;
};

// One morph target of a primitive (glTF 2.0 §3.7.2.2): per-vertex displacements.
struct MorphTarget {
  std::vector<float> positions;  // xyz per vertex
  std::vector<float> normals;    // xyz per vertex, or empty
};

struct Primitive {
  int node = -1;  // index into LoadedScene::nodes
  int mesh = -1;  // index of the file's mesh, and of the primitive in it (for messages)
  int mesh_primitive = -1;
  int material = -1;  // index into LoadedScene::materials, or -1 (default white)
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
  std::vector<float> positions;  // xyz per vertex, local frame
  std::vector<float> normals;    // xyz per vertex (always filled)
  std::vector<float> uvs;        // uv per vertex (TEXCOORD_0), empty when absent
  // Every TEXCOORD_n set (texcoords[0] equals uvs); a material's texCoord picks one.
  std::vector<std::vector<float>> texcoords;
  std::vector<uint32_t> indices;  // 3 per triangle, all < vertex count
  // Skinning (skin >= 0): `influences` (4 per JOINTS_n / WEIGHTS_n set) joint slots per vertex,
  // indices into LoadedScene::skins[skin].joints, weights normalised to sum 1.
  int skin = -1;
  int influences = 0;
  std::vector<uint16_t> joints;
  std::vector<float> weights;
  // Morph targets: `positions` and `normals` hold the base shape plus the weighted targets;
  // the base shape is kept here to apply other weights (render/skin.h, SetMorphWeights).
  std::vector<MorphTarget> targets;
  std::vector<double> morph_weights;  // the weights applied
  std::vector<float> base_positions, base_normals;
  bool normals_computed = false;  // the file gave none: recomputed after morphing
  size_t num_vertices() const { return positions.size() / 3; }
  size_t num_triangles() const { return indices.size() / 3; }
};

struct Node {
  std::string name;
  int parent = -1;                                      // -1 for a root of the rendered scene
  bool in_scene = false;                                // reached from the default scene's roots
  Eigen::Matrix4d local = Eigen::Matrix4d::Identity();  // rest transform relative to parent
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity();  // rest transform in the scene
  int mesh = -1;
  int skin = -1;
};

// A glTF skin (§3.7.3): the joints (node indices) and one inverse bind matrix per joint
// (identity where the file gives none, which is accepted only when that is what the rest
// pose needs: render/skin.h).
struct Skin {
  std::string name;
  std::vector<int> joints;
  std::vector<Eigen::Matrix4d> inverse_bind;
};

struct LoadedScene {
  std::filesystem::path path;
  std::vector<Node> nodes;  // every node of the file (parent set for the rendered ones)
  std::vector<Primitive> primitives;
  std::vector<Skin> skins;
  std::vector<std::string> mesh_names;  // per mesh of the file
  std::vector<Material> materials;
  std::vector<Texture> textures;

  // Index of the node named `name`, or -1.
  int FindNode(const std::string& name) const;
  // True when `node` is `ancestor` or below it.
  bool IsUnder(int node, int ancestor) const;
};

Result<LoadedScene> LoadGltf(const std::filesystem::path& path);

// Smooth (area-weighted) vertex normals of `p`'s positions; +Y where no triangle gives one.
void ComputeNormals(Primitive& p);

// Decodes an image file (PNG, JPEG, ...) into a linear-light texture (sRGB decoded).
Result<Texture> LoadTextureFile(const std::filesystem::path& path);

// Writing, for generated assets: each mesh becomes one node (named `name`, children of the
// node named `parent` when not empty) with one indexed triangle primitive and its own
// material. Written as `.glb` or `.gltf` (embedded buffer) by extension.
struct MeshToWrite {
  std::string name;
  std::string parent;                    // "" for a root node
  Eigen::Vector3d translation{0, 0, 0};  // node translation
  std::vector<float> positions;          // xyz, node-local
  std::vector<float> normals;            // xyz, unit
  std::vector<uint32_t> indices;
  Eigen::Vector4f base_color{0.8f, 0.8f, 0.8f, 1.0f};  // linear
  float roughness = 0.6f;
};
Status WriteGltf(const std::filesystem::path& path, const std::vector<MeshToWrite>& meshes,
                 const std::string& generator);

}  // namespace headwarp::render
