#include "synth/motion/motive_csv.h"

#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <map>
#include <optional>

#include "core/log.h"

namespace headwarp::motion {

namespace {

std::string Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return std::string(s);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string Cell(const std::vector<std::string>& row, size_t c) {
  return c < row.size() ? Trim(row[c]) : std::string();
}

std::optional<double> ParseNumber(const std::string& s) {
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

// Motive's "Length Units" values (and the short forms) in metres.
std::optional<double> MetresPerUnit(const std::string& units) {
  const std::string u = Lower(units);
  if (u == "meters" || u == "metres" || u == "m") return 1.0;
  if (u == "centimeters" || u == "centimetres" || u == "cm") return 0.01;
  if (u == "millimeters" || u == "millimetres" || u == "mm") return 0.001;
  if (u == "inches" || u == "in") return 0.0254;
  return std::nullopt;
}

std::string List(const std::vector<std::string>& names, size_t at_most = 40) {
  std::string s;
  for (size_t i = 0; i < names.size() && i < at_most; ++i) {
    s += (s.empty() ? "" : ", ") + names[i];
  }
  if (names.size() > at_most) s += ", ... (" + std::to_string(names.size()) + " in all)";
  return s;
}

// The X/Y/Z position columns of one (type, name) in the file.
struct PositionColumns {
  std::string type;
  std::array<int, 3> col{-1, -1, -1};
};

}  // namespace

bool IsMotiveCsv(std::string_view bytes) {
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  return bytes.substr(0, 15) == "Format Version,";
}

Result<MotiveTake> ParseMotiveCsv(std::string_view bytes, const std::string& name,
                                  const std::vector<std::string>& markers) {
  // ParseCsv takes the metadata line as its "header" and keeps every later non-blank line
  // with its line number: the header rows and the data rows.
  HW_ASSIGN_OR_RETURN(CsvTable file, ParseCsv(bytes, name));
  const std::string line1 = name + ":1";
  MotiveTake take;

  // 1. Metadata: key, value pairs.
  std::map<std::string, std::string> meta;
  for (size_t i = 0; i + 1 < file.header.size(); i += 2) {
    meta[Lower(Trim(file.header[i]))] = Trim(file.header[i + 1]);
  }
  for (const char* key : {"export frame rate", "capture frame rate"}) {
    const auto it = meta.find(key);
    if (it == meta.end() || it->second.empty()) continue;
    const auto rate = ParseNumber(it->second);
    if (!rate || !(*rate > 0)) {
      return InvalidInput(line1,
                          std::string("metadata '") + key + "' is '" + it->second +
                              "', not a positive number of frames per second",
                          "re-export the take from Motive, or declare the rate "
                          "(--declared-rate-hz)");
    }
    take.export_rate_hz = *rate;
    break;
  }
  if (const auto it = meta.find("length units"); it != meta.end()) {
    take.length_units = it->second;
    const auto scale = MetresPerUnit(it->second);
    if (!scale) {
      return InvalidInput(line1, "metadata 'Length Units' is '" + it->second + "'",
                          "export in Meters, Centimeters or Millimeters");
    }
    take.metres_per_unit = *scale;
  } else {
    LogWarning(name +
               ": no 'Length Units' in the metadata line; positions are taken as metres "
               "(the rotations do not depend on the unit)");
  }

  // 2. Header rows, up to the "Frame,Time (Seconds),X,Y,Z,..." row.
  std::optional<size_t> type_row, name_row, component_row, axis_row;
  for (size_t r = 0; r < file.rows.size() && !axis_row; ++r) {
    const auto& row = file.rows[r];
    const std::string c0 = Lower(Cell(row, 0)), c1 = Lower(Cell(row, 1));
    if (c0 == "frame" && c1.rfind("time", 0) == 0) {
      axis_row = r;
      continue;
    }
    const std::string label = c0.empty() ? c1 : c0;
    if (label == "type") {
      type_row = r;
    } else if (label == "name") {
      name_row = r;
    } else if (label.empty()) {
      for (size_t c = 2; c < row.size(); ++c) {
        const std::string v = Lower(Cell(row, c));
        if (v == "position" || v == "rotation") component_row = r;
      }
    }
    // "ID", "Parent" and unknown labelled rows carry nothing the importer needs.
  }
  if (!axis_row) {
    return InvalidInput(name,
                        "a Motive export (it starts with 'Format Version') but no "
                        "'Frame,Time (Seconds),X,Y,Z,...' header row follows",
                        "export the CSV from Motive with 'Header information' enabled");
  }
  const auto& axes = file.rows[*axis_row];
  const std::string axis_line = name + ":" + std::to_string(file.line_numbers[*axis_row]);
  if (!name_row || !component_row) {
    return InvalidInput(axis_line,
                        std::string("the Motive header has no '") + (name_row ? "" : "Name") +
                            (!name_row && !component_row ? "' row and no '" : "") +
                            (component_row ? "" : "Position") + "' row above this line",
                        "export the CSV from Motive with 'Header information' enabled");
  }

  // 3. Position triples by name and type.
  std::map<std::string, std::vector<PositionColumns>> by_name;
  for (size_t c = 2; c < axes.size(); ++c) {
    if (Lower(Cell(file.rows[*component_row], c)) != "position") continue;
    const std::string n = Cell(file.rows[*name_row], c);
    const std::string type = type_row ? Cell(file.rows[*type_row], c) : std::string("Marker");
    const std::string axis = Lower(Cell(axes, c));
    const int k = axis == "x" ? 0 : axis == "y" ? 1 : axis == "z" ? 2 : -1;
    if (n.empty() || k < 0) continue;
    auto& sets = by_name[n];
    if (sets.empty()) take.marker_names.push_back(n);
    PositionColumns* set = nullptr;
    for (auto& s : sets) {
      if (s.type == type && s.col[k] < 0) set = &s;
    }
    if (set == nullptr) set = &sets.emplace_back(PositionColumns{type, {-1, -1, -1}});
    set->col[k] = static_cast<int>(c);
  }

  take.table.path = name;
  take.table.header.assign(axes.size(), std::string());
  take.table.header[1] = "time_s";
  for (const std::string& wanted : markers) {
    // Exact name first, then the name after an asset prefix ("Head:HeadTop" for "HeadTop").
    std::vector<std::string> found;
    if (by_name.count(wanted) > 0) {
      found.push_back(wanted);
    } else {
      for (const std::string& n : take.marker_names) {
        const size_t colon = n.rfind(':');
        if (colon != std::string::npos && n.substr(colon + 1) == wanted) found.push_back(n);
      }
    }
    if (found.empty()) {
      return NotFound(name, "no marker '" + wanted + "' in the Motive header",
                      "markers with positions in this file: " + List(take.marker_names));
    }
    if (found.size() > 1) {
      return InvalidInput(name, "marker '" + wanted + "' matches " + List(found),
                          "name the marker with its asset prefix");
    }
    // A physical marker ("Marker") is measured; "Rigid Body Marker" / "Bone Marker" columns
    // are constraints (where the solved asset expects the marker), used only if alone.
    const PositionColumns* pick = nullptr;
    for (const auto& s : by_name[found[0]]) {
      if (Lower(s.type) == "marker") pick = &s;
    }
    if (pick == nullptr) {
      for (const auto& s : by_name[found[0]]) {
        if (pick == nullptr && Lower(s.type).find("marker") != std::string::npos) pick = &s;
      }
      if (pick == nullptr) {
        return InvalidInput(
            name, "'" + found[0] + "' is a " + by_name[found[0]][0].type + ", not a marker",
            "name markers (Type 'Marker'); markers here: " + List(take.marker_names));
      }
      LogWarning(name + ": '" + found[0] + "' has only '" + pick->type +
                 "' columns (the solved asset's expected position, not the measured marker)");
    }
    for (int k = 0; k < 3; ++k) {
      const char* axis_name = std::array<const char*, 3>{"X", "Y", "Z"}[k];
      if (pick->col[k] < 0) {
        return InvalidInput(axis_line,
                            "marker '" + found[0] + "' has no " + axis_name + " position column");
      }
      std::string& h = take.table.header[static_cast<size_t>(pick->col[k])];
      if (!h.empty()) {
        return InvalidInput(name, "marker '" + found[0] + "' is named twice in the marker lists");
      }
      h = wanted + std::array<const char*, 3>{"_x", "_y", "_z"}[k];
    }
  }

  // 4. The data rows, untouched.
  for (size_t r = *axis_row + 1; r < file.rows.size(); ++r) {
    take.table.rows.push_back(std::move(file.rows[r]));
    take.table.line_numbers.push_back(file.line_numbers[r]);
  }
  return take;
}

}  // namespace headwarp::motion
