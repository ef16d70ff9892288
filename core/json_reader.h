// JsonReader: the one reader of the fields of headwarp's JSON files (model files, frame-wise
// models). Every error names the file, the field's path ("model.angles[yaw].states[1].samples")
// and what to do; Keys() makes an unknown (e.g. misspelt) key an error, so a file never means
// something other than what it says. A template over the JSON type, so that core includes no
// JSON library: the modules that read JSON instantiate it with nlohmann::json.
//
//   JsonReader<nlohmann::json> r(path, "retrain the model");
//   HW_RETURN_IF_ERROR(r.Keys(j, "model", {"format", "version", "rate_hz"}));
//   HW_ASSIGN_OR_RETURN(const double rate_hz, r.Number(j, "rate_hz", "model"));
#pragma once

#include <cmath>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/status.h"

namespace headwarp {

template <typename Json>
class JsonReader {
 public:
  // `file` is named in every error, `fix` is the advice every error gives.
  JsonReader(std::string file, std::string fix) : file_(std::move(file)), fix_(std::move(fix)) {}

  const std::string& file() const { return file_; }

  Status Bad(const std::string& path, const std::string& problem) const {
    return InvalidInput(file_, path + " " + problem, fix_);
  }

  // `obj` at `path` is an object with no key outside `allowed`.
  Status Keys(const Json& obj, const std::string& path,
              std::initializer_list<std::string_view> allowed) const {
    if (!obj.is_object()) return Bad(path, "is not an object");
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      bool known = false;
      for (std::string_view k : allowed) known = known || k == it.key();
      if (!known) return Bad(path + "." + it.key(), "is not a known field (misspelt?)");
    }
    return Status::Ok();
  }

  Result<const Json*> Field(const Json& obj, const std::string& key,
                            const std::string& path) const {
    if (!obj.is_object()) return Bad(path, "is not an object");
    auto it = obj.find(key);
    if (it == obj.end()) return Bad(path + "." + key, "is missing");
    return &*it;
  }
  Result<double> ToNumber(const Json& v, const std::string& path) const {
    if (!v.is_number()) return Bad(path, "is not a number (non-finite numbers are invalid)");
    const double d = v.template get<double>();
    if (!std::isfinite(d)) return Bad(path, "is not finite");
    return d;
  }
  Result<double> Number(const Json& obj, const std::string& key, const std::string& path) const {
    HW_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, path));
    return ToNumber(*v, path + "." + key);
  }
  Result<std::string> String(const Json& obj, const std::string& key,
                             const std::string& path) const {
    HW_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, path));
    if (!v->is_string()) return Bad(path + "." + key, "is not a string");
    return v->template get<std::string>();
  }
  Result<bool> Bool(const Json& obj, const std::string& key, const std::string& path) const {
    HW_ASSIGN_OR_RETURN(const Json* v, Field(obj, key, path));
    if (!v->is_boolean()) return Bad(path + "." + key, "is not true/false");
    return v->template get<bool>();
  }
  // An array of finite numbers, of `size` entries unless size < 0.
  Result<std::vector<double>> Numbers(const Json& v, const std::string& path, int size = -1) const {
    if (!v.is_array()) return Bad(path, "is not an array");
    if (size >= 0 && static_cast<int>(v.size()) != size) {
      return Bad(path,
                 "has " + std::to_string(v.size()) + " values, expected " + std::to_string(size));
    }
    std::vector<double> out(v.size());
    for (size_t i = 0; i < v.size(); ++i) {
      HW_ASSIGN_OR_RETURN(out[i], ToNumber(v[i], path + "[" + std::to_string(i) + "]"));
    }
    return out;
  }
  Result<Eigen::VectorXd> Vector(const Json& v, const std::string& path, int size) const {
    HW_ASSIGN_OR_RETURN(std::vector<double> values, Numbers(v, path, size));
    return Eigen::VectorXd(
        Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<int>(values.size())));
  }

 private:
  std::string file_;
  std::string fix_;
};

}  // namespace headwarp
