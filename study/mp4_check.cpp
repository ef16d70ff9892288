#include "study/mp4_check.h"

#include <cstdint>
#include <fstream>
#include <string>
#include <vector>

namespace headwarp::study {

namespace fs = std::filesystem;

namespace {

uint64_t ReadBE(const unsigned char* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}

struct Box {
  std::string type;
  uint64_t offset = 0;  // of the header
  uint64_t size = 0;    // whole box
  uint64_t header = 0;  // 8 or 16 bytes
};

// The boxes between `begin` and `end`; an error when they do not tile the range exactly.
Result<std::vector<Box>> ReadBoxes(std::ifstream& f, uint64_t begin, uint64_t end,
                                   const std::string& path, const std::string& where) {
  std::vector<Box> boxes;
  uint64_t pos = begin;
  while (pos < end) {
    if (end - pos < 8) {
      return InvalidInput(path,
                          std::to_string(end - pos) + " stray bytes at offset " +
                              std::to_string(pos) + " in " + where,
                          "the file is truncated or corrupt; render it again");
    }
    unsigned char h[16];
    f.seekg(static_cast<std::streamoff>(pos));
    f.read(reinterpret_cast<char*>(h), 8);
    if (!f) return IoError(path, "cannot read at offset " + std::to_string(pos));
    Box b;
    b.offset = pos;
    b.size = ReadBE(h, 4);
    b.type.assign(reinterpret_cast<const char*>(h + 4), 4);
    b.header = 8;
    if (b.size == 1) {
      if (end - pos < 16) return InvalidInput(path, "truncated box header in " + where);
      f.read(reinterpret_cast<char*>(h + 8), 8);
      if (!f) return IoError(path, "cannot read at offset " + std::to_string(pos + 8));
      b.size = ReadBE(h + 8, 8);
      b.header = 16;
    } else if (b.size == 0) {
      b.size = end - pos;  // extends to the end
    }
    if (b.size < b.header || b.size > end - pos) {
      return InvalidInput(path,
                          "box '" + b.type + "' at offset " + std::to_string(pos) + " claims " +
                              std::to_string(b.size) + " bytes but " + std::to_string(end - pos) +
                              " remain in " + where,
                          "the file is truncated (an interrupted write?); render it again");
    }
    boxes.push_back(b);
    pos += b.size;
  }
  return boxes;
}

}  // namespace

Result<Mp4Info> InspectMp4(const fs::path& path) {
  const std::string p = path.string();
  std::error_code ec;
  const uint64_t file_size = fs::file_size(path, ec);
  if (ec) return NotFound(p, "cannot stat the video: " + ec.message());
  std::ifstream f(path, std::ios::binary);
  if (!f) return IoError(p, "cannot open the video");
  HW_ASSIGN_OR_RETURN(const std::vector<Box> top, ReadBoxes(f, 0, file_size, p, "the file"));
  if (top.empty() || top[0].type != "ftyp") {
    return InvalidInput(p, "does not start with an 'ftyp' box, so it is not an MP4");
  }
  const Box* moov = nullptr;
  const Box* mdat = nullptr;
  for (const auto& b : top) {
    if (b.type == "moov" && moov == nullptr) moov = &b;
    if (b.type == "mdat" && mdat == nullptr) mdat = &b;
  }
  if (moov == nullptr) return InvalidInput(p, "has no 'moov' box (index); it is incomplete");
  if (mdat == nullptr) return InvalidInput(p, "has no 'mdat' box (media data)");
  Mp4Info info;
  info.faststart = moov->offset < mdat->offset;
  HW_ASSIGN_OR_RETURN(
      const std::vector<Box> inner,
      ReadBoxes(f, moov->offset + moov->header, moov->offset + moov->size, p, "the 'moov' box"));
  bool have_mvhd = false;
  for (const auto& b : inner) {
    if (b.type == "trak") ++info.num_tracks;
    if (b.type != "mvhd") continue;
    unsigned char v[32];
    const uint64_t body = b.size - b.header;
    if (body < 20) return InvalidInput(p, "the 'mvhd' box is too short");
    f.seekg(static_cast<std::streamoff>(b.offset + b.header));
    f.read(reinterpret_cast<char*>(v), body >= 32 ? 32 : 20);
    if (!f) return IoError(p, "cannot read the 'mvhd' box");
    const int version = v[0];
    uint64_t timescale = 0, duration = 0;
    if (version == 1) {
      if (body < 32) return InvalidInput(p, "the version-1 'mvhd' box is too short");
      timescale = ReadBE(v + 20, 4);
      duration = ReadBE(v + 24, 8);
    } else {
      timescale = ReadBE(v + 12, 4);
      duration = ReadBE(v + 16, 4);
    }
    if (timescale == 0) return InvalidInput(p, "the 'mvhd' box has a zero timescale");
    info.duration_s = static_cast<double>(duration) / static_cast<double>(timescale);
    have_mvhd = true;
  }
  if (!have_mvhd) return InvalidInput(p, "the 'moov' box has no 'mvhd' (movie header)");
  if (info.num_tracks == 0) return InvalidInput(p, "the movie has no tracks");
  return info;
}

}  // namespace headwarp::study
