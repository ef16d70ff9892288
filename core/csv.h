// CSV: the project's tabular text format (features, curves, segments, answers).
//
// Reading: a header row names the columns; blank lines and lines starting with '#' are
// skipped; fields may be double-quoted ("a,b" and "" for a quote). Every row keeps its line
// number so errors can say "curve.csv:17: column 'rx': 'abc' is not a number".
// Writing: FormatDouble gives the shortest text that reads back to the same double, so a
// curve written and read again is bit-identical.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace headwarp {

struct CsvTable {
  std::string path;  // for messages
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> line_numbers;  // 1-based line of each row in the file

  // Index of the column named `name`, or -1.
  int Column(std::string_view name) const;
  // Like Column(), but an error naming the file and the columns present when missing.
  Result<int> RequireColumn(std::string_view name) const;
  // The field parsed as a finite double, or an error with file, line and column.
  Result<double> Number(size_t row, int column) const;
  // An error naming the first non-empty column name that appears twice (for tables whose
  // header row names the columns; a Motive export's metadata row repeats values).
  Status CheckUniqueColumns() const;
};

Result<CsvTable> ParseCsv(std::string_view text, std::string path_for_messages);
Result<CsvTable> ReadCsv(const std::filesystem::path& path);

// Shortest round-trip decimal text of `v` ("0.1", "1e-07", "nan").
std::string FormatDouble(double v);
// Quotes a field when it holds a comma, quote or newline.
std::string CsvField(std::string_view s);

}  // namespace headwarp
