#include "synth/motion/bvh.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "core/csv.h"
#include "core/limits.h"

namespace headwarp::motion {

namespace {

struct Token {
  std::string_view text;
  int line;
};

std::vector<Token> Tokenize(std::string_view text, size_t begin, size_t end, int first_line) {
  std::vector<Token> out;
  int line = first_line;
  size_t i = begin;
  while (i < end) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
      continue;
    }
    if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
      continue;
    }
    size_t j = i;
    while (j < end && !std::isspace(static_cast<unsigned char>(text[j]))) ++j;
    out.push_back({text.substr(i, j - i), line});
    i = j;
  }
  return out;
}

bool ParseNumber(std::string_view s, double& v) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (b < e && *b == '+') ++b;
  const auto [p, ec] = std::from_chars(b, e, v);
  return ec == std::errc() && p == e && b != e;
}

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

class HierarchyParser {
 public:
  HierarchyParser(std::vector<Token> tokens, const std::string& name, BvhFile& out)
      : tok_(std::move(tokens)), name_(name), out_(out) {}

  Status Parse() {
    if (!More() || tok_[pos_].text != "HIERARCHY") return Error("expected 'HIERARCHY'");
    ++pos_;
    if (!More() || tok_[pos_].text != "ROOT") return Error("expected 'ROOT'");
    ++pos_;
    HW_RETURN_IF_ERROR(Joint(-1, false));
    if (More())
      return Error("unexpected '" + std::string(tok_[pos_].text) + "' after the root joint");
    return Status::Ok();
  }

 private:
  bool More() const { return pos_ < tok_.size(); }
  int Line() const { return More() ? tok_[pos_].line : (tok_.empty() ? 1 : tok_.back().line); }
  Status Error(const std::string& what) const {
    return InvalidInput(name_ + ":" + std::to_string(Line()), what);
  }
  Status Expect(std::string_view t) {
    if (!More() || tok_[pos_].text != t) {
      return Error("expected '" + std::string(t) + "'" +
                   (More() ? ", found '" + std::string(tok_[pos_].text) + "'" : " before the end"));
    }
    ++pos_;
    return Status::Ok();
  }
  Result<double> Number() {
    if (!More()) return Error("expected a number before the end");
    double v = 0;
    if (!ParseNumber(tok_[pos_].text, v) || !std::isfinite(v)) {
      return Error("'" + std::string(tok_[pos_].text) + "' is not a finite number");
    }
    ++pos_;
    return v;
  }

  Status Joint(int parent, bool end_site) {
    BvhJoint j;
    j.parent = parent;
    j.end_site = end_site;
    if (end_site) {
      HW_RETURN_IF_ERROR(Expect("Site"));
      j.name = (parent >= 0 ? out_.joints[parent].name : std::string()) + "_End";
    } else {
      if (!More()) return Error("expected a joint name");
      j.name = std::string(tok_[pos_].text);
      if (j.name == "{") return Error("joint without a name");
      ++pos_;
    }
    HW_RETURN_IF_ERROR(Expect("{"));
    HW_RETURN_IF_ERROR(Expect("OFFSET"));
    for (int k = 0; k < 3; ++k) {
      HW_ASSIGN_OR_RETURN(j.offset[k], Number());
    }
    if (!end_site && More() && tok_[pos_].text == "CHANNELS") {
      ++pos_;
      HW_ASSIGN_OR_RETURN(double count, Number());
      if (count < 0 || count > 6 || count != std::floor(count)) {
        return Error("CHANNELS count must be 0..6");
      }
      for (int k = 0; k < static_cast<int>(count); ++k) {
        if (!More()) return Error("expected a channel name");
        const std::string c = Lower(tok_[pos_].text);
        BvhChannel ch;
        if (c == "xposition")
          ch = BvhChannel::kXpos;
        else if (c == "yposition")
          ch = BvhChannel::kYpos;
        else if (c == "zposition")
          ch = BvhChannel::kZpos;
        else if (c == "xrotation")
          ch = BvhChannel::kXrot;
        else if (c == "yrotation")
          ch = BvhChannel::kYrot;
        else if (c == "zrotation")
          ch = BvhChannel::kZrot;
        else
          return Error("unknown channel '" + std::string(tok_[pos_].text) + "'");
        j.channels.push_back(ch);
        ++pos_;
      }
    }
    j.first_channel = out_.num_channels;
    if (out_.num_channels + static_cast<int64_t>(j.channels.size()) > limits::kMaxBvhChannels) {
      return CheckCap(name_ + ":" + std::to_string(Line()), "the channel count",
                      out_.num_channels + static_cast<int64_t>(j.channels.size()),
                      limits::kMaxBvhChannels);
    }
    out_.num_channels += static_cast<int>(j.channels.size());
    const int index = static_cast<int>(out_.joints.size());
    out_.joints.push_back(std::move(j));
    if (++depth_ > 256) return Error("joint hierarchy deeper than 256");
    while (true) {
      if (!More()) return Error("missing '}' for joint '" + out_.joints[index].name + "'");
      const std::string_view t = tok_[pos_].text;
      if (t == "}") {
        ++pos_;
        break;
      }
      if (end_site) return Error("'End Site' takes only an OFFSET");
      if (t == "JOINT") {
        ++pos_;
        HW_RETURN_IF_ERROR(Joint(index, false));
      } else if (t == "End") {
        ++pos_;
        HW_RETURN_IF_ERROR(Joint(index, true));
      } else {
        return Error("expected 'JOINT', 'End Site' or '}', found '" + std::string(t) + "'");
      }
    }
    --depth_;
    return Status::Ok();
  }

  std::vector<Token> tok_;
  const std::string& name_;
  BvhFile& out_;
  size_t pos_ = 0;
  int depth_ = 0;
};

// Splits off one line (without '\n' or '\r') starting at pos.
std::string_view NextLine(std::string_view text, size_t& pos) {
  const size_t end = text.find('\n', pos);
  std::string_view line =
      text.substr(pos, (end == std::string_view::npos ? text.size() : end) - pos);
  pos = end == std::string_view::npos ? text.size() : end + 1;
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) {
    line.remove_suffix(1);
  }
  return line;
}

}  // namespace

int BvhFile::FindJoint(std::string_view name) const {
  for (size_t i = 0; i < joints.size(); ++i) {
    if (!joints[i].end_site && joints[i].name == name) return static_cast<int>(i);
  }
  const std::string want = Lower(name);
  for (size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].end_site) continue;
    std::string n = Lower(joints[i].name);
    const size_t colon = n.rfind(':');
    if (n == want || (colon != std::string::npos && n.substr(colon + 1) == want)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

Mat3 BvhFile::LocalRotation(int joint, size_t frame) const {
  const BvhJoint& j = joints[joint];
  const std::vector<double>& row = frames[frame];
  Mat3 r = Mat3::Identity();
  for (size_t k = 0; k < j.channels.size(); ++k) {
    const double a = DegToRad(row[j.first_channel + k]);
    switch (j.channels[k]) {
      case BvhChannel::kXrot:
        r = r * AxisRotation(Axis::kX, a);
        break;
      case BvhChannel::kYrot:
        r = r * AxisRotation(Axis::kY, a);
        break;
      case BvhChannel::kZrot:
        r = r * AxisRotation(Axis::kZ, a);
        break;
      default:
        break;
    }
  }
  return r;
}

Result<BvhFile> ParseBvh(std::string_view text, const std::string& name) {
  BvhFile bvh;
  size_t motion = std::string_view::npos;
  // Find the MOTION keyword at the start of a line (after optional spaces).
  {
    size_t pos = 0;
    while (pos < text.size()) {
      const size_t line_start = pos;
      std::string_view line = NextLine(text, pos);
      size_t k = 0;
      while (k < line.size() && std::isspace(static_cast<unsigned char>(line[k]))) ++k;
      if (line.substr(k) == "MOTION") {
        motion = line_start;
        break;
      }
    }
  }
  if (motion == std::string_view::npos) {
    return InvalidInput(name, "no MOTION section", "a BVH file has HIERARCHY, then MOTION");
  }
  HW_RETURN_IF_ERROR(HierarchyParser(Tokenize(text, 0, motion, 1), name, bvh).Parse());
  int line = 1 + static_cast<int>(
                     std::count(text.begin(), text.begin() + static_cast<long>(motion), '\n'));
  size_t pos = motion;
  NextLine(text, pos);  // MOTION
  ++line;
  auto where = [&](int l) { return name + ":" + std::to_string(l); };
  auto header_value = [&](std::string_view key, double& value) -> Status {
    std::string_view l;
    while (pos < text.size()) {
      l = NextLine(text, pos);
      ++line;
      if (!l.empty()) break;
    }
    const int this_line = line - 1;
    size_t k = 0;
    while (k < l.size() && std::isspace(static_cast<unsigned char>(l[k]))) ++k;
    l.remove_prefix(k);
    if (l.substr(0, key.size()) != key) {
      return InvalidInput(where(this_line), "expected '" + std::string(key) + "'");
    }
    std::string_view v = l.substr(key.size());
    while (!v.empty() && std::isspace(static_cast<unsigned char>(v.front()))) v.remove_prefix(1);
    if (!ParseNumber(v, value) || !std::isfinite(value)) {
      return InvalidInput(where(this_line), "'" + std::string(key) + "' value '" + std::string(v) +
                                                "' is not a number");
    }
    return Status::Ok();
  };
  double frames_d = 0;
  HW_RETURN_IF_ERROR(header_value("Frames:", frames_d));
  if (frames_d < 1 || frames_d != std::floor(frames_d)) {
    return InvalidInput(where(line - 1),
                        "'Frames:' must be a positive integer, not " + FormatDouble(frames_d),
                        "a BVH file needs at least one frame of motion");
  }
  // Before any reservation: the cap, then what the rest of the file can hold (a row of C
  // values takes at least 2C bytes with its separators and newline).
  HW_RETURN_IF_ERROR(CheckCap(where(line - 1), "'Frames:'", frames_d,
                              static_cast<double>(limits::kMaxMotionFrames)));
  const auto frames = static_cast<int64_t>(frames_d);
  const int64_t row_bytes = 2 * std::max(1, bvh.num_channels);
  const auto rest = static_cast<int64_t>(text.size() - pos);
  if (frames > (rest + 1) / row_bytes) {
    return InvalidInput(where(line - 1),
                        "'Frames: " + std::to_string(frames) + "' but the rest of the file (" +
                            std::to_string(rest) + " bytes) can hold at most " +
                            std::to_string((rest + 1) / row_bytes) + " rows of " +
                            std::to_string(bvh.num_channels) + " values",
                        "the file is truncated or the frame count is wrong");
  }
  HW_RETURN_IF_ERROR(header_value("Frame Time:", bvh.frame_time_s));
  if (!(bvh.frame_time_s > 0)) {
    return InvalidInput(where(line - 1), "'Frame Time:' must be > 0 seconds",
                        "write the sampling interval, e.g. 0.0333333 for 30 fps");
  }
  if (!(bvh.frame_time_s >= limits::kMinFrameTimeS && bvh.frame_time_s <= limits::kMaxFrameTimeS)) {
    return InvalidInput(where(line - 1),
                        "'Frame Time: " + FormatDouble(bvh.frame_time_s) + "' must be between " +
                            FormatDouble(limits::kMinFrameTimeS) + " and " +
                            FormatDouble(limits::kMaxFrameTimeS) + " seconds",
                        "write the sampling interval, e.g. 0.0333333 for 30 fps");
  }
  bvh.frames.reserve(static_cast<size_t>(frames));
  std::vector<double> row;
  while (pos < text.size()) {
    std::string_view l = NextLine(text, pos);
    const int this_line = line++;
    size_t k = 0;
    while (k < l.size() && std::isspace(static_cast<unsigned char>(l[k]))) ++k;
    if (k == l.size()) continue;
    if (static_cast<int64_t>(bvh.frames.size()) == frames) {
      return InvalidInput(where(this_line),
                          "more frame rows than 'Frames: " + std::to_string(frames) + "'");
    }
    row.clear();
    size_t i = k;
    while (i < l.size()) {
      while (i < l.size() && std::isspace(static_cast<unsigned char>(l[i]))) ++i;
      if (i == l.size()) break;
      size_t j = i;
      while (j < l.size() && !std::isspace(static_cast<unsigned char>(l[j]))) ++j;
      double v = 0;
      const std::string_view field = l.substr(i, j - i);
      if (!ParseNumber(field, v)) {
        return InvalidInput(where(this_line), "value " + std::to_string(row.size() + 1) + " '" +
                                                  std::string(field) + "' is not a number");
      }
      if (!std::isfinite(v)) {
        return InvalidInput(where(this_line), "value " + std::to_string(row.size() + 1) + " '" +
                                                  std::string(field) + "' is not finite");
      }
      row.push_back(v);
      i = j;
    }
    if (static_cast<int>(row.size()) != bvh.num_channels) {
      return InvalidInput(where(this_line), "frame " + std::to_string(bvh.frames.size()) + " has " +
                                                std::to_string(row.size()) +
                                                " values; the hierarchy has " +
                                                std::to_string(bvh.num_channels) + " channels");
    }
    bvh.frames.push_back(row);
  }
  if (static_cast<int64_t>(bvh.frames.size()) != frames) {
    return InvalidInput(name,
                        "'Frames: " + std::to_string(frames) + "' but " +
                            std::to_string(bvh.frames.size()) + " frame rows",
                        "the file is truncated or the frame count is wrong");
  }
  return bvh;
}

Result<std::vector<int>> BvhChain(const BvhFile& bvh, int ref, int head, const std::string& name) {
  std::vector<int> chain;
  int j = head;
  while (j >= 0 && j != ref) {
    chain.push_back(j);
    j = bvh.joints[j].parent;
  }
  if (j != ref) {
    return InvalidInput(name,
                        "joint '" + bvh.joints[ref].name + "' is not an ancestor of '" +
                            bvh.joints[head].name + "'",
                        "pick a torso joint above the head with --ref-joint");
  }
  std::reverse(chain.begin(), chain.end());
  return chain;
}

Mat3 BvhRelativeRotation(const BvhFile& bvh, const std::vector<int>& chain, size_t frame) {
  Mat3 r = Mat3::Identity();
  for (int j : chain) r = r * bvh.LocalRotation(j, frame);
  return r;
}

}  // namespace headwarp::motion
