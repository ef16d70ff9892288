#include "synth/motion/npy.h"

#include <zip.h>
#include <zlib.h>

#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <memory>

#include "core/file_util.h"
#include "core/limits.h"

namespace headwarp::motion {

namespace {

// A cursor over the header's Python-dict literal.
class HeaderParser {
 public:
  HeaderParser(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  void SkipSpace() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool Eat(char c) {
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  bool Peek(char c) {
    SkipSpace();
    return pos_ < text_.size() && text_[pos_] == c;
  }
  Result<std::string> String() {
    SkipSpace();
    if (pos_ >= text_.size() || (text_[pos_] != '\'' && text_[pos_] != '"')) {
      return Error("expected a quoted string");
    }
    const char q = text_[pos_++];
    const size_t end = text_.find(q, pos_);
    if (end == std::string_view::npos) return Error("unterminated string");
    std::string s(text_.substr(pos_, end - pos_));
    pos_ = end + 1;
    return s;
  }
  Result<bool> Bool() {
    SkipSpace();
    if (text_.substr(pos_, 4) == "True") {
      pos_ += 4;
      return true;
    }
    if (text_.substr(pos_, 5) == "False") {
      pos_ += 5;
      return false;
    }
    return Error("expected True or False");
  }
  Result<std::vector<int64_t>> Tuple() {
    if (!Eat('(')) return Error("expected a shape tuple");
    std::vector<int64_t> shape;
    while (!Eat(')')) {
      SkipSpace();
      size_t start = pos_;
      while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) ++pos_;
      if (start == pos_) return Error("expected a non-negative integer in the shape");
      if (pos_ - start > 15) return Error("shape dimension too large");
      shape.push_back(std::stoll(std::string(text_.substr(start, pos_ - start))));
      if (!Eat(',') && !Peek(')')) return Error("expected ',' or ')' in the shape");
    }
    return shape;
  }
  Status Error(std::string_view what) const {
    return InvalidInput(name_, "malformed .npy header: " + std::string(what) + " at offset " +
                                   std::to_string(pos_) + " of '" + std::string(text_) + "'");
  }

 private:
  std::string_view text_;
  const std::string& name_;
  size_t pos_ = 0;
};

uint64_t ReadLe(const unsigned char* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

}  // namespace

Result<NpyArray> ParseNpy(std::string_view bytes, const std::string& name, bool allow_integers,
                          int64_t leading_columns) {
  static constexpr char kMagic[] = "\x93NUMPY";
  if (bytes.size() < 10 || std::memcmp(bytes.data(), kMagic, 6) != 0) {
    return InvalidInput(name, "not a .npy array (no \\x93NUMPY magic)",
                        "write it with numpy.save / numpy.savez");
  }
  const auto* u = reinterpret_cast<const unsigned char*>(bytes.data());
  const int major = u[6];
  size_t header_len = 0;
  size_t header_start = 0;
  if (major == 1) {
    header_len = ReadLe(u + 8, 2);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) return InvalidInput(name, "truncated .npy header");
    header_len = ReadLe(u + 8, 4);
    header_start = 12;
  } else {
    return Unsupported(name, ".npy format version " + std::to_string(major) + "." +
                                 std::to_string(u[7]) + " (1.0, 2.0 and 3.0 are read)");
  }
  if (header_start + header_len > bytes.size()) {
    return InvalidInput(name, "truncated .npy header (" + std::to_string(bytes.size()) +
                                  " bytes, header needs " +
                                  std::to_string(header_start + header_len) + ")");
  }
  HeaderParser p(bytes.substr(header_start, header_len), name);
  std::string descr;
  bool fortran = false;
  std::vector<int64_t> shape;
  bool have_descr = false, have_fortran = false, have_shape = false;
  if (!p.Eat('{')) return p.Error("expected '{'");
  while (!p.Eat('}')) {
    HW_ASSIGN_OR_RETURN(std::string key, p.String());
    if (!p.Eat(':')) return p.Error("expected ':'");
    if (key == "descr") {
      if (p.Peek('[')) {
        return Unsupported(name, "structured dtype (record array)",
                           "store a plain float32/float64 array");
      }
      HW_ASSIGN_OR_RETURN(descr, p.String());
      have_descr = true;
    } else if (key == "fortran_order") {
      HW_ASSIGN_OR_RETURN(fortran, p.Bool());
      have_fortran = true;
    } else if (key == "shape") {
      HW_ASSIGN_OR_RETURN(shape, p.Tuple());
      have_shape = true;
    } else {
      return p.Error("unknown key '" + key + "'");
    }
    if (!p.Eat(',') && !p.Peek('}')) return p.Error("expected ',' or '}'");
  }
  if (!have_descr || !have_fortran || !have_shape) {
    return p.Error("needs the keys 'descr', 'fortran_order' and 'shape'");
  }
  if (fortran) {
    return Unsupported(name, "array is in Fortran (column-major) order",
                       "save a C-order copy: numpy.ascontiguousarray(a)");
  }
  int item = 0;
  enum class Kind { kFloat, kInt, kUint } kind = Kind::kFloat;
  if (descr == "<f4") {
    item = 4;
  } else if (descr == "<f8") {
    item = 8;
  } else if (allow_integers && (descr == "<i4" || descr == "<i8" || descr == "|i1")) {
    kind = Kind::kInt;
    item = descr == "|i1" ? 1 : descr[2] - '0';
  } else if (allow_integers && (descr == "<u4" || descr == "<u8" || descr == "|u1")) {
    kind = Kind::kUint;
    item = descr == "|u1" ? 1 : descr[2] - '0';
  } else {
    std::string why = "dtype '" + descr + "' is not read";
    if (!descr.empty() && descr[0] == '>') why += " (big-endian)";
    return Unsupported(name, why,
                       std::string("store little-endian float32 ('<f4') or float64 ('<f8')") +
                           (allow_integers ? " or a little-endian integer" : ""));
  }
  HW_RETURN_IF_ERROR(CheckCap(name, "the number of dimensions", shape.size(),
                              static_cast<size_t>(limits::kMaxArrayDims)));
  int64_t count = 1;
  for (int64_t d : shape) {
    if (d > 0 && count > limits::kMaxArrayElements / d) {
      return InvalidInput(name,
                          "the array's shape holds more than " +
                              std::to_string(limits::kMaxArrayElements) + " elements",
                          "headwarp reads arrays up to that size");
    }
    count *= d;
  }
  const size_t data_start = header_start + header_len;
  const size_t need = static_cast<size_t>(count) * static_cast<size_t>(item);
  const size_t have = bytes.size() - data_start;
  if (have < need) {
    return InvalidInput(name, "truncated .npy data: " + std::to_string(have) +
                                  " bytes, shape needs " + std::to_string(need));
  }
  if (have > need) {
    return InvalidInput(name, std::to_string(have - need) + " bytes after the array data",
                        "the file is not a single .npy array");
  }
  // Optionally only the leading columns of a 2-D array (e.g. the body joints of SMPL-X poses),
  // so a long capture is not converted in full.
  int64_t rows = 1, cols = count, keep = count;
  if (shape.size() == 2) {
    rows = shape[0];
    cols = keep = shape[1];
    if (leading_columns >= 0 && leading_columns < cols) keep = leading_columns;
  }
  NpyArray a;
  a.descr = descr;
  a.shape = shape;
  a.file_shape = shape;
  if (shape.size() == 2) a.shape[1] = keep;
  a.data.resize(static_cast<size_t>(rows * keep));
  if (a.data.empty()) return a;  // no element: nothing to copy (and no buffer to copy into)
  const unsigned char* d = u + data_start;
  auto convert = [&](int64_t src) {
    const uint64_t bits = ReadLe(d + static_cast<size_t>(src) * static_cast<size_t>(item), item);
    double v = 0;
    if (kind == Kind::kFloat) {
      if (item == 4) {
        const auto b32 = static_cast<uint32_t>(bits);
        float f;
        std::memcpy(&f, &b32, 4);
        v = f;
      } else {
        std::memcpy(&v, &bits, 8);
      }
    } else if (kind == Kind::kInt) {
      const int shift = 64 - 8 * item;
      v = static_cast<double>(static_cast<int64_t>(bits << shift) >> shift);
    } else {
      v = static_cast<double>(bits);
    }
    return v;
  };
  const bool little = std::endian::native == std::endian::little;
  for (int64_t r = 0; r < rows; ++r) {
    double* out = a.data.data() + r * keep;
    const int64_t base = r * cols;
    if (little && kind == Kind::kFloat && item == 4) {
      // The common case: floats in the host's byte order, no byte shuffling.
      for (int64_t c = 0; c < keep; ++c) {
        float f;
        std::memcpy(&f, d + 4 * (base + c), 4);
        out[c] = f;
      }
    } else if (little && kind == Kind::kFloat) {
      std::memcpy(out, d + 8 * base, static_cast<size_t>(keep) * 8);
    } else {
      for (int64_t c = 0; c < keep; ++c) out[c] = convert(base + c);
    }
  }
  return a;
}

namespace {

struct ZipCloser {
  void operator()(zip_t* z) const { zip_discard(z); }
};
using ZipPtr = std::unique_ptr<zip_t, ZipCloser>;

struct ZipFileCloser {
  void operator()(zip_file_t* f) const { zip_fclose(f); }
};

std::string ZipErrorText(int code) {
  zip_error_t e;
  zip_error_init_with_code(&e, code);
  std::string s = zip_error_strerror(&e);
  zip_error_fini(&e);
  return s;
}

Result<ZipPtr> OpenZipMemory(std::string_view archive, const std::string& name) {
  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* src = zip_source_buffer_create(archive.data(), archive.size(), 0, &err);
  if (src == nullptr) {
    std::string msg = zip_error_strerror(&err);
    zip_error_fini(&err);
    return Internal(name + ": libzip: " + msg);
  }
  zip_t* z = zip_open_from_source(src, ZIP_RDONLY | ZIP_CHECKCONS, &err);
  if (z == nullptr) {
    std::string msg = zip_error_strerror(&err);
    zip_error_fini(&err);
    zip_source_free(src);
    return InvalidInput(name, "not a readable npz/zip archive (" + msg + "); truncated or damaged?",
                        "re-download or re-export the file with numpy.savez");
  }
  zip_error_fini(&err);
  return ZipPtr(z);
}

// A member's bytes in an uninitialised buffer (members are tens of MB: no zero-fill pass).
struct MemberBytes {
  std::unique_ptr<char[]> data;
  size_t size = 0;
  std::string_view view() const { return {data.get(), size}; }
};

Result<MemberBytes> ReadMember(zip_t* z, const std::string& name, const std::string& key,
                               uint64_t archive_bytes) {
  const std::string member = key + ".npy";
  const zip_int64_t index = zip_name_locate(z, member.c_str(), 0);
  if (index < 0) {
    std::string present;
    const zip_int64_t n = zip_get_num_entries(z, 0);
    for (zip_int64_t i = 0; i < n; ++i) {
      const char* nm = zip_get_name(z, static_cast<zip_uint64_t>(i), 0);
      if (nm != nullptr) present += (present.empty() ? "" : ", ") + std::string(nm);
    }
    if (present.empty()) {
      return NotFound(name, "no array '" + key + "' in the archive: the archive is empty",
                      "re-export the file with numpy.savez");
    }
    return NotFound(name, "no array '" + key + "' in the archive", "it has: " + present);
  }
  zip_stat_t st;
  zip_stat_init(&st);
  if (zip_stat_index(z, static_cast<zip_uint64_t>(index), 0, &st) != 0 ||
      !(st.valid & ZIP_STAT_SIZE)) {
    return InvalidInput(name, "cannot read the size of member '" + member + "'");
  }
  // Before the buffer: a stored member cannot be larger than the archive, a deflated one
  // not more than deflate's 1032:1 (and no array is larger than the element cap allows).
  const bool stored = (st.valid & ZIP_STAT_COMP_METHOD) && st.comp_method == ZIP_CM_STORE;
  const uint64_t max_bytes =
      std::min<uint64_t>(stored ? archive_bytes : 1032 * archive_bytes + 1024,
                         static_cast<uint64_t>(limits::kMaxArrayElements) * 16 + 65536);
  if (st.size > max_bytes) {
    return CheckCap(name, "member '" + member + "' size (bytes)", st.size, max_bytes,
                    "the archive is damaged or holds an array too large for headwarp");
  }
  std::unique_ptr<zip_file_t, ZipFileCloser> f(
      zip_fopen_index(z, static_cast<zip_uint64_t>(index), 0));
  if (!f) {
    return InvalidInput(name, "cannot open member '" + member + "': " + zip_strerror(z));
  }
  MemberBytes bytes{std::unique_ptr<char[]>(new char[static_cast<size_t>(st.size) + 1]),
                    static_cast<size_t>(st.size)};
  zip_int64_t got = 0;
  while (static_cast<zip_uint64_t>(got) < st.size) {
    const zip_int64_t r =
        zip_fread(f.get(), bytes.data.get() + got, st.size - static_cast<zip_uint64_t>(got));
    if (r < 0) {
      return InvalidInput(
          name, "member '" + member + "' is damaged: " + std::string(zip_file_strerror(f.get())));
    }
    if (r == 0) break;
    got += r;
  }
  if (static_cast<zip_uint64_t>(got) != st.size) {
    return InvalidInput(name, "member '" + member + "' is truncated (" + std::to_string(got) +
                                  " of " + std::to_string(st.size) + " bytes)");
  }
  // libzip checks the CRC of deflated members only; stored ones (what numpy.savez writes)
  // are checked here.
  if ((st.valid & ZIP_STAT_CRC) &&
      crc32(crc32(0L, Z_NULL, 0), reinterpret_cast<const Bytef*>(bytes.data.get()),
            static_cast<uInt>(bytes.size)) != st.crc) {
    return InvalidInput(name, "member '" + member + "' is damaged (its CRC-32 does not match)",
                        "re-download or re-export the file");
  }
  return bytes;
}

}  // namespace

Result<NpyArray> ReadNpzArrayFromMemory(std::string_view archive, const std::string& name,
                                        const std::string& key, bool allow_integers,
                                        int64_t leading_columns) {
  HW_ASSIGN_OR_RETURN(ZipPtr z, OpenZipMemory(archive, name));
  HW_ASSIGN_OR_RETURN(MemberBytes bytes, ReadMember(z.get(), name, key, archive.size()));
  return ParseNpy(bytes.view(), name + ": " + key, allow_integers, leading_columns);
}

Result<NpyArray> ReadNpzArray(const std::filesystem::path& path, const std::string& key,
                              bool allow_integers) {
  HW_ASSIGN_OR_RETURN(std::string archive, ReadFile(path));
  return ReadNpzArrayFromMemory(archive, path.string(), key, allow_integers);
}

Result<std::vector<std::string>> ListNpz(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(std::string archive, ReadFile(path));
  HW_ASSIGN_OR_RETURN(ZipPtr z, OpenZipMemory(archive, path.string()));
  std::vector<std::string> names;
  const zip_int64_t n = zip_get_num_entries(z.get(), 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* nm = zip_get_name(z.get(), static_cast<zip_uint64_t>(i), 0);
    if (nm == nullptr) continue;
    std::string s = nm;
    if (s.size() > 4 && s.substr(s.size() - 4) == ".npy") s.resize(s.size() - 4);
    names.push_back(s);
  }
  return names;
}

std::string FormatNpy(const std::string& descr, const std::vector<int64_t>& shape,
                      std::string_view raw_data, bool fortran_order) {
  std::string dict = "{'descr': '" + descr +
                     "', 'fortran_order': " + (fortran_order ? "True" : "False") + ", 'shape': (";
  for (size_t i = 0; i < shape.size(); ++i) {
    dict += std::to_string(shape[i]);
    if (shape.size() == 1 || i + 1 < shape.size()) dict += ",";
    if (i + 1 < shape.size()) dict += " ";
  }
  dict += "), }";
  // Pad with spaces so that magic + len + header is a multiple of 64, ending in '\n'.
  size_t total = 10 + dict.size() + 1;
  dict.append((64 - total % 64) % 64, ' ');
  dict += '\n';
  std::string out("\x93NUMPY\x01\x00", 8);
  out += static_cast<char>(dict.size() & 0xff);
  out += static_cast<char>((dict.size() >> 8) & 0xff);
  out += dict;
  out.append(raw_data.data(), raw_data.size());
  return out;
}

std::string FormatNpyF8(const std::vector<int64_t>& shape, const std::vector<double>& data) {
  std::string raw(data.size() * 8, '\0');
  for (size_t i = 0; i < data.size(); ++i) {
    uint64_t bits;
    std::memcpy(&bits, &data[i], 8);
    for (int b = 0; b < 8; ++b) raw[i * 8 + b] = static_cast<char>((bits >> (8 * b)) & 0xff);
  }
  return FormatNpy("<f8", shape, raw);
}

std::string FormatNpyF4(const std::vector<int64_t>& shape, const std::vector<float>& data) {
  std::string raw(data.size() * 4, '\0');
  for (size_t i = 0; i < data.size(); ++i) {
    uint32_t bits;
    std::memcpy(&bits, &data[i], 4);
    for (int b = 0; b < 4; ++b) raw[i * 4 + b] = static_cast<char>((bits >> (8 * b)) & 0xff);
  }
  return FormatNpy("<f4", shape, raw);
}

Status WriteNpz(const std::filesystem::path& path, const std::vector<NpzMember>& members) {
  const std::filesystem::path part = PartPath(path);
  std::error_code ec;
  std::filesystem::remove(part, ec);
  int err = 0;
  zip_t* z = zip_open(part.string().c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  if (z == nullptr) return IoError(path.string(), "cannot create zip: " + ZipErrorText(err));
  for (const NpzMember& m : members) {
    zip_source_t* src = zip_source_buffer(z, m.bytes.data(), m.bytes.size(), 0);
    const zip_int64_t index =
        src == nullptr ? -1 : zip_file_add(z, (m.key + ".npy").c_str(), src, ZIP_FL_OVERWRITE);
    if (index < 0) {
      if (src != nullptr) zip_source_free(src);
      const std::string msg = zip_strerror(z);
      zip_discard(z);
      return IoError(path.string(), "cannot add '" + m.key + "': " + msg);
    }
    // Stored, not deflated: what numpy.savez writes (BEAT2's files are stored too).
    zip_set_file_compression(z, static_cast<zip_uint64_t>(index), ZIP_CM_STORE, 0);
  }
  // zip_close reads the buffers now (they must outlive this call, which they do).
  if (zip_close(z) != 0) {
    const std::string msg = zip_strerror(z);
    zip_discard(z);
    std::filesystem::remove(part, ec);
    return IoError(path.string(), "cannot write zip: " + msg);
  }
  std::filesystem::rename(part, path, ec);
  if (ec) return IoError(path.string(), "cannot rename the part file: " + ec.message());
  return Status::Ok();
}

}  // namespace headwarp::motion
