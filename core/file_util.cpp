#include "core/file_util.h"

#include <openssl/evp.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <memory>
#include <system_error>

#include "core/interrupt.h"

namespace headwarp {

namespace fs = std::filesystem;

Status CheckReadableFile(const fs::path& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) {
    return NotFound(path.string(), "no such file", "check the path");
  }
  if (fs::is_directory(st)) {
    return InvalidInput(path.string(), "is a directory, not a file", "name a file inside it");
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    return IoError(path.string(), std::string("cannot be opened: ") + std::strerror(errno));
  }
  std::fclose(f);
  return Status::Ok();
}

Result<std::string> ReadFile(const fs::path& path) {
  HW_RETURN_IF_ERROR(CheckReadableFile(path));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) return IoError(path.string(), std::string("cannot be opened: ") + std::strerror(errno));
  std::string out;
  std::array<char, 1 << 16> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f.get())) > 0) out.append(buf.data(), n);
  if (std::ferror(f.get())) return IoError(path.string(), "read failed");
  return out;
}

fs::path PartPath(const fs::path& path) {
  fs::path p = path;
  p += ".part";
  return p;
}

AtomicFile::AtomicFile(fs::path final_path)
    : final_path_(std::move(final_path)), part_path_(PartPath(final_path_)) {}

AtomicFile::~AtomicFile() {
  if (file_ != nullptr) std::fclose(file_);
  if (!committed_) {
    std::error_code ec;
    fs::remove(part_path_, ec);
  }
  if (registered_) UnregisterPartFile(part_path_);
}

// Messages name the final file (what the user asked for), not the part file.
Status AtomicFile::Open() {
  std::error_code ec;
  if (final_path_.has_parent_path()) fs::create_directories(final_path_.parent_path(), ec);
  RegisterPartFile(part_path_);  // before it exists: an interrupt never misses it
  registered_ = true;
  file_ = std::fopen(part_path_.c_str(), "wb");
  if (file_ == nullptr) {
    return IoError(final_path_.string(), std::string("cannot be created: ") + std::strerror(errno),
                   "check that the output folder exists and is writable");
  }
  return Status::Ok();
}

Status AtomicFile::Write(std::string_view bytes) {
  HW_CHECK(file_ != nullptr) << "AtomicFile::Write before Open: " << final_path_;
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    return IoError(final_path_.string(), std::string("cannot be written: ") + std::strerror(errno),
                   "is the disk full? nothing was written under this name");
  }
  return Status::Ok();
}

Status AtomicFile::Commit() {
  HW_CHECK(file_ != nullptr) << "AtomicFile::Commit before Open: " << final_path_;
  const bool flush_failed = std::fflush(file_) != 0;
  const int flush_errno = errno;
  const bool close_failed = std::fclose(file_) != 0;
  file_ = nullptr;
  if (flush_failed || close_failed) {
    return IoError(
        final_path_.string(),
        std::string("cannot be written: ") + std::strerror(flush_failed ? flush_errno : errno),
        "is the disk full? nothing was written under this name");
  }
  // An interrupt after this point must not leave a truncated file: the part file is complete.
  std::error_code ec;
  fs::rename(part_path_, final_path_, ec);
  if (ec) return IoError(final_path_.string(), "cannot rename the finished file: " + ec.message());
  committed_ = true;
  return Status::Ok();
}

Status WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  AtomicFile f(path);
  HW_RETURN_IF_ERROR(f.Open());
  HW_RETURN_IF_ERROR(f.Write(bytes));
  return f.Commit();
}

namespace {

struct Sha256 {
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx{EVP_MD_CTX_new(), &EVP_MD_CTX_free};
  Sha256() { HW_CHECK(ctx && EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) == 1); }
  void Update(const void* data, size_t n) { HW_CHECK(EVP_DigestUpdate(ctx.get(), data, n) == 1); }
  std::string HexDigest() {
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    HW_CHECK(EVP_DigestFinal_ex(ctx.get(), md, &len) == 1);
    static const char* kHex = "0123456789abcdef";
    std::string out;
    for (unsigned int i = 0; i < len; ++i) {
      out += kHex[md[i] >> 4];
      out += kHex[md[i] & 15];
    }
    return out;
  }
};

}  // namespace

std::string Sha256Hex(std::string_view bytes) {
  Sha256 h;
  h.Update(bytes.data(), bytes.size());
  return h.HexDigest();
}

Result<std::string> Sha256File(const fs::path& path) {
  HW_RETURN_IF_ERROR(CheckReadableFile(path));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) return IoError(path.string(), "cannot be opened");
  Sha256 h;
  std::array<char, 1 << 16> buf;
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f.get())) > 0) h.Update(buf.data(), n);
  if (std::ferror(f.get())) return IoError(path.string(), "read failed");
  return h.HexDigest();
}

}  // namespace headwarp
