// NumPy .npy / .npz reading, strict: what the SMPL-X importer needs and nothing more.
//
// ParseNpy(bytes) -> NpyArray: the header (magic "\x93NUMPY", version 1.0, 2.0 or 3.0, a
// Python-dict literal with 'descr', 'fortran_order' and 'shape') and the data, converted to
// double. Accepted dtypes: little-endian float '<f4', '<f8' (and, for scalars and labels only
// when allow_integers is set, '<i4', '<i8', '<u4', '<u8', '|u1', '|i1'). Big-endian data,
// Fortran order, object arrays, strings and a data length that does not match the shape are
// errors naming the array and the problem.
// ReadNpzArray(path, key) opens the zip with libzip (stored or deflated members) and parses
// member `key`.npy.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace headwarp::motion {

struct NpyArray {
  std::string descr;                // e.g. "<f4"
  std::vector<int64_t> shape;       // of `data`; empty for a scalar
  std::vector<int64_t> file_shape;  // as stored (differs from shape with leading_columns)
  std::vector<double> data;         // C order
  int64_t size() const { return static_cast<int64_t>(data.size()); }
};

// `name` appears in messages, e.g. "x.npz: poses". With leading_columns >= 0, a 2-D array
// is returned with only its first leading_columns columns (shape[1] says so); the whole
// file is still validated.
Result<NpyArray> ParseNpy(std::string_view bytes, const std::string& name,
                          bool allow_integers = false, int64_t leading_columns = -1);

// The member names of a zip (npz) archive, without the ".npy" suffix.
Result<std::vector<std::string>> ListNpz(const std::filesystem::path& path);
Result<NpyArray> ReadNpzArray(const std::filesystem::path& path, const std::string& key,
                              bool allow_integers = false);
// The same on an in-memory archive; `name` is used in messages.
Result<NpyArray> ReadNpzArrayFromMemory(std::string_view archive, const std::string& name,
                                        const std::string& key, bool allow_integers = false,
                                        int64_t leading_columns = -1);

// A .npy file's bytes (version 1.0) for a C-order array with the given header `descr` and raw
// little-endian data bytes; no checks (tests build broken files with it).
std::string FormatNpy(const std::string& descr, const std::vector<int64_t>& shape,
                      std::string_view raw_data, bool fortran_order = false);
std::string FormatNpyF8(const std::vector<int64_t>& shape, const std::vector<double>& data);
std::string FormatNpyF4(const std::vector<int64_t>& shape, const std::vector<float>& data);

// Writes a zip of stored (uncompressed, as numpy.savez) members `key`.npy to `path`
// atomically: npz fixtures and exports.
struct NpzMember {
  std::string key;    // without ".npy"
  std::string bytes;  // a whole .npy file
};
Status WriteNpz(const std::filesystem::path& path, const std::vector<NpzMember>& members);

}  // namespace headwarp::motion
