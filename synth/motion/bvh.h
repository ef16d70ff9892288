// BVH (Biovision Hierarchy) motion files: parse, pick joints, compose rotations.
//
// ParseBvh(text) -> BvhFile: HIERARCHY (ROOT / JOINT / End Site, OFFSET, CHANNELS with any
// order of the six channel names per joint) and MOTION ("Frames: N", "Frame Time: dt", N rows
// of as many numbers as there are channels). Strict: a missing brace, an unknown channel, a
// row with the wrong count, a non-number or NaN, zero frames or dt <= 0 is an error naming
// the file and line.
// Rotations follow the BVH convention: a joint's local rotation is the product of its
// rotation channels in the order listed, R = R_c1 * R_c2 * R_c3 (degrees), applied to column
// vectors; the rest pose has all joint frames aligned with the file's axes.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/rotation.h"
#include "core/status.h"

namespace headwarp::motion {

enum class BvhChannel { kXpos, kYpos, kZpos, kXrot, kYrot, kZrot };

struct BvhJoint {
  std::string name;
  int parent = -1;  // index into BvhFile::joints; -1 for the root
  Vec3 offset = Vec3::Zero();
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // column of channels[0] in a frame row
  bool end_site = false;  // "End Site": no channels, no name of its own
};

struct BvhFile {
  std::vector<BvhJoint> joints;
  int num_channels = 0;
  double frame_time_s = 0;
  std::vector<std::vector<double>> frames;  // frames x num_channels

  // Index of the joint `name` (exact, then case-insensitive ignoring a "prefix:" namespace),
  // or -1.
  int FindJoint(std::string_view name) const;
  // Local rotation of joint j in frame f.
  Mat3 LocalRotation(int joint, size_t frame) const;
};

Result<BvhFile> ParseBvh(std::string_view text, const std::string& name);

// Joint indices from `ref` (exclusive) down to `head` (inclusive); error when ref is not an
// ancestor of head.
Result<std::vector<int>> BvhChain(const BvhFile& bvh, int ref, int head, const std::string& name);

// R_ref^-1 * R_head in the ref joint's frame: the product of the local rotations along the chain.
Mat3 BvhRelativeRotation(const BvhFile& bvh, const std::vector<int>& chain, size_t frame);

}  // namespace headwarp::motion
