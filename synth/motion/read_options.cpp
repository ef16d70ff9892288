#include "synth/motion/read_options.h"

#include <charconv>
#include <cmath>
#include <functional>
#include <sstream>
#include <vector>

namespace headwarp::motion {
namespace {

Result<double> Number(const std::string& text, const std::string& where, const std::string& key) {
  double v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || end != text.data() + text.size() || !std::isfinite(v)) {
    return InvalidInput(where, "motion_read." + key + " is '" + text + "', not a number");
  }
  return v;
}

std::vector<std::string> Names(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  for (std::string name; std::getline(s, name, ',');) {
    if (!name.empty()) out.push_back(name);
  }
  return out;
}

}  // namespace

Result<MotionReadOptions> MotionReadOptionsFromKeys(const std::map<std::string, std::string>& keys,
                                                    const std::string& where) {
  MotionReadOptions o;
  using Setter = std::function<Status(const std::string&, const std::string&)>;
  const auto text = [](std::string* field) -> Setter {
    return [field](const std::string&, const std::string& v) {
      *field = v;
      return Status::Ok();
    };
  };
  const auto number = [&where](double* field) -> Setter {
    return [field, &where](const std::string& key, const std::string& v) -> Status {
      HW_ASSIGN_OR_RETURN(*field, Number(v, where, key));
      return Status::Ok();
    };
  };
  const std::map<std::string, Setter> setters = {
      {"head_joint", text(&o.head_joint)},
      {"ref_joint", text(&o.ref_joint)},
      {"forward", text(&o.source_forward)},
      {"declared_rate_hz", number(&o.declared_rate_hz)},
      {"euler_order", text(&o.euler_order)},
      {"angle_unit", text(&o.angle_unit)},
      {"column_prefix", text(&o.column_prefix)},
      {"head_markers",
       [&o](const std::string&, const std::string& v) {
         o.head_markers = Names(v);
         return Status::Ok();
       }},
      {"body_markers",
       [&o](const std::string&, const std::string& v) {
         o.body_markers = Names(v);
         return Status::Ok();
       }},
      {"lowpass",
       [&o, &where](const std::string& key, const std::string& v) -> Status {
         if (v != "true" && v != "false") {
           return InvalidInput(where, "motion_read." + key + " is '" + v + "'",
                               "use true or false");
         }
         o.lowpass = v == "true";
         return Status::Ok();
       }},
      {"lowpass_hz", number(&o.lowpass_cutoff_hz)},
  };
  for (const auto& [key, value] : keys) {
    const auto it = setters.find(key);
    if (it == setters.end()) {
      std::string known;
      for (const auto& [name, unused] : setters) known += (known.empty() ? "" : ", ") + name;
      return InvalidInput(where, "unknown motion_read key '" + key + "'", "known keys: " + known);
    }
    HW_RETURN_IF_ERROR(it->second(key, value));
  }
  return o;
}

}  // namespace headwarp::motion
