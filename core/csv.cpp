#include "core/csv.h"

#include <charconv>
#include <cmath>
#include <string_view>
#include <unordered_map>

#include "core/file_util.h"

namespace headwarp {

namespace {

// A field as it may appear in a message: printable ASCII kept, other bytes as \xNN, at most
// 40 characters (a binary file given as CSV never dumps its bytes into the terminal).
std::string Printable(std::string_view s) {
  static const char* kHex = "0123456789abcdef";
  std::string out;
  for (const char c : s.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      out += "\\x";
      out += kHex[u >> 4];
      out += kHex[u & 15];
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

}  // namespace

int CsvTable::Column(std::string_view name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

Result<int> CsvTable::RequireColumn(std::string_view name) const {
  const int c = Column(name);
  if (c >= 0) return c;
  std::string present;
  for (const auto& h : header) present += (present.empty() ? "" : ", ") + Printable(h);
  return InvalidInput(path, "missing column '" + std::string(name) + "'",
                      "the header has: " + present);
}

Status CsvTable::CheckUniqueColumns() const {
  std::unordered_map<std::string_view, size_t> seen;
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i].empty()) continue;
    const auto [it, fresh] = seen.emplace(header[i], i);
    if (!fresh) {
      return InvalidInput(path,
                          "column '" + Printable(header[i]) + "' appears twice (columns " +
                              std::to_string(it->second + 1) + " and " + std::to_string(i + 1) +
                              ")",
                          "rename or remove one of them");
    }
  }
  return Status::Ok();
}

Result<double> CsvTable::Number(size_t row, int column) const {
  const auto where = [&] { return path + ":" + std::to_string(line_numbers[row]); };
  if (column < 0 || static_cast<size_t>(column) >= rows[row].size()) {
    return InvalidInput(where(), "row has " + std::to_string(rows[row].size()) +
                                     " fields, expected at least " + std::to_string(column + 1));
  }
  const std::string& f = rows[row][column];
  double v = 0;
  const char* b = f.data();
  const char* e = f.data() + f.size();
  while (b < e && *b == ' ') ++b;
  while (e > b && (e[-1] == ' ' || e[-1] == '\r')) --e;
  if (b < e && *b == '+') ++b;
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e || b == e) {
    return InvalidInput(where(), "column '" + Printable(header[column]) + "': '" + Printable(f) +
                                     "' is not a number");
  }
  if (!std::isfinite(v)) {
    return InvalidInput(where(), "column '" + Printable(header[column]) + "': '" + Printable(f) +
                                     "' is not finite");
  }
  return v;
}

namespace {

// Splits one record starting at `pos`; advances pos past its line end. Quoted fields may
// not span lines (none of the project's files need that).
Status SplitLine(std::string_view text, size_t& pos, std::vector<std::string>& fields,
                 const std::string& path, int line) {
  fields.clear();
  std::string field;
  bool quoted = false;
  bool was_quoted = false;
  for (; pos < text.size(); ++pos) {
    const char c = text[pos];
    if (quoted) {
      if (c == '"') {
        if (pos + 1 < text.size() && text[pos + 1] == '"') {
          field += '"';
          ++pos;
        } else {
          quoted = false;
        }
      } else if (c == '\n') {
        return InvalidInput(path + ":" + std::to_string(line), "unterminated quoted field");
      } else {
        field += c;
      }
      continue;
    }
    if (c == '"' && field.empty() && !was_quoted) {
      quoted = was_quoted = true;
    } else if (c == ',') {
      fields.push_back(std::move(field));
      field.clear();
      was_quoted = false;
    } else if (c == '\n') {
      ++pos;
      break;
    } else if (c != '\r') {
      field += c;
    }
  }
  if (quoted) return InvalidInput(path + ":" + std::to_string(line), "unterminated quoted field");
  fields.push_back(std::move(field));
  return Status::Ok();
}

bool IsSkippable(std::string_view text, size_t pos) {
  size_t e = text.find('\n', pos);
  if (e == std::string_view::npos) e = text.size();
  std::string_view line = text.substr(pos, e - pos);
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  return line.empty() || line.front() == '#';
}

}  // namespace

Result<CsvTable> ParseCsv(std::string_view text, std::string path_for_messages) {
  CsvTable t;
  t.path = std::move(path_for_messages);
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // BOM
  if (const size_t nul = text.find('\0'); nul != std::string_view::npos) {
    return InvalidInput(
        t.path, "is not a text CSV file (a zero byte at offset " + std::to_string(nul) + ")",
        "give the CSV export, not a binary file");
  }
  size_t pos = 0;
  int line = 0;
  std::vector<std::string> fields;
  bool have_header = false;
  while (pos < text.size()) {
    ++line;
    if (IsSkippable(text, pos)) {
      const size_t e = text.find('\n', pos);
      pos = e == std::string_view::npos ? text.size() : e + 1;
      continue;
    }
    HW_RETURN_IF_ERROR(SplitLine(text, pos, fields, t.path, line));
    if (!have_header) {
      for (auto& f : fields) {
        while (!f.empty() && f.front() == ' ') f.erase(f.begin());
        while (!f.empty() && f.back() == ' ') f.pop_back();
      }
      t.header = fields;
      have_header = true;
    } else {
      t.rows.push_back(fields);
      t.line_numbers.push_back(line);
    }
  }
  if (!have_header) return InvalidInput(t.path, "empty file: no header row");
  return t;
}

Result<CsvTable> ReadCsv(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  return ParseCsv(text, path.string());
}

std::string FormatDouble(double v) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  HW_CHECK(ec == std::errc());
  return std::string(buf, ptr);
}

std::string CsvField(std::string_view s) {
  if (s.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(s);
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

}  // namespace headwarp
