// The JSON of model files (docs/model.md): VecJson writes vectors (mixtures: gmm_json.h),
// ModelJsonReader reads fields back, naming the path of every missing or malformed field in
// its error ("model.angles[yaw].states[1].samples is missing"). Internal to synth/model.
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/json_reader.h"
#include "core/status.h"
#include "synth/gmm/gmm_json.h"

namespace headwarp::model {

inline nlohmann::json VecJson(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

// The model file's reader: JsonReader (core/json_reader.h) with the model's advice.
class ModelJsonReader : public JsonReader<nlohmann::json> {
 public:
  explicit ModelJsonReader(std::string what)
      : JsonReader(std::move(what),
                   "the model file is damaged or not a headwarp model; retrain it") {}
};

}  // namespace headwarp::model
