// OptiTrack Motive CSV exports -> the flat marker table the marker importer reads.
//
// A Motive export (Data Export: CSV, "Header information" on) is laid out as
//   line 1   metadata pairs: Format Version,1.23,Take Name,...,Capture Frame Rate,120.000000,
//            Export Frame Rate,120.000000,...,Rotation Type,Quaternion,Length Units,Meters,...
//   header   ,Type,Marker,...,Rigid Body,...,Rigid Body Marker,...  (label in column 0 or 1)
//            ,Name,Head:HeadTop,...
//            ,ID,...   and, in newer versions, ,Parent,...
//            ,,Position,Position,Position,Rotation,...,Mean Marker Error,...
//            Frame,Time (Seconds),X,Y,Z,X,Y,Z,W,...
//   data     0,0.000000,12.3,1701.2,40.5,...   (an empty cell: the marker was not seen)
// ParseMotiveCsv finds the header rows by their labels, picks for every marker the user names
// the X/Y/Z "Position" columns (a physical "Marker" column before a "Rigid Body Marker" /
// "Bone Marker" constraint of the same name; a name also matches the part after the asset
// prefix "Asset:" when that is unambiguous), and returns the data rows untouched with their
// line numbers, the time column named `time_s` and the chosen columns `<marker>_x/_y/_z`.
// Rate: Export Frame Rate (else Capture Frame Rate); positions scale to metres by Length Units.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/csv.h"
#include "core/status.h"

namespace headwarp::motion {

// True when the text starts (after an optional UTF-8 BOM) with Motive's "Format Version,".
bool IsMotiveCsv(std::string_view bytes);

struct MotiveTake {
  // header: "time_s" for "Time (Seconds)", "<marker>_x/_y/_z" (the names asked for) for the
  // chosen columns, empty for every other column; rows and line_numbers as in the file.
  CsvTable table;
  double export_rate_hz = 0;  // Export Frame Rate, else Capture Frame Rate; 0 when absent
  std::string length_units;   // as written ("Meters", "Millimeters", ...); empty when absent
  double metres_per_unit = 1;
  std::vector<std::string> marker_names;  // every Position-bearing name in the file, in order
};

// `markers` are the names to map (may be empty: only the layout and metadata are read, e.g.
// to list the names in an error). Errors name the file and line.
Result<MotiveTake> ParseMotiveCsv(std::string_view bytes, const std::string& name,
                                  const std::vector<std::string>& markers);

}  // namespace headwarp::motion
