// Files: whole-file reads, atomic writes and content hashes.
//
// Outputs are atomic (docs/architecture.md): AtomicFile writes `name.part` and renames it to
// `name` on Commit(); destroyed without Commit() it removes the part file, so an interrupted
// run never leaves a truncated file under a final name and never touches an existing one.
// Errors name the final file; an interrupt (core/interrupt.h) removes the part file.
#pragma once

#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.h"

namespace headwarp {

// The whole file as bytes. NotFound for a missing file, InvalidInput for a directory.
Result<std::string> ReadFile(const std::filesystem::path& path);

// Ok when `path` names a readable regular file; otherwise a Status naming it.
Status CheckReadableFile(const std::filesystem::path& path);

// `path` + ".part": the temporary name every writer uses.
std::filesystem::path PartPath(const std::filesystem::path& path);

class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path final_path);
  ~AtomicFile();  // removes the part file unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // Opens `final.part` for writing (creating parent directories).
  Status Open();
  // Appends bytes; Open() must have succeeded.
  Status Write(std::string_view bytes);
  // Flushes, closes and renames onto the final name (replacing it).
  Status Commit();

  const std::filesystem::path& final_path() const { return final_path_; }
  const std::filesystem::path& part_path() const { return part_path_; }

 private:
  std::filesystem::path final_path_;
  std::filesystem::path part_path_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
  bool registered_ = false;  // with the interrupt handler (core/interrupt.h)
};

// Writes `bytes` to `path` atomically.
Status WriteFileAtomic(const std::filesystem::path& path, std::string_view bytes);

// Lower-case hex SHA-256 of bytes, or of a file's content.
std::string Sha256Hex(std::string_view bytes);
Result<std::string> Sha256File(const std::filesystem::path& path);

}  // namespace headwarp
