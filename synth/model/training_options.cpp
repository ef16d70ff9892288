#include "synth/model/training_options.h"

#include <algorithm>
#include <cmath>

namespace headwarp::model {

const std::vector<std::string>& KnownInputNames() {
  static const std::vector<std::string> kNames = {"prev_log_duration",
                                                  "prev_log_amplitude",
                                                  "signed_position",
                                                  "other_log_duration",
                                                  "other_log_amplitude",
                                                  "other_phase",
                                                  "log_energy",
                                                  "d_log_energy",
                                                  "loudness",
                                                  "log_f0",
                                                  "voicing",
                                                  "log_energy_ahead",
                                                  "voicing_ahead"};
  return kNames;
}

std::vector<std::string> DefaultInputs() {
  return {"prev_log_duration", "prev_log_amplitude", "signed_position", "log_energy", "log_f0"};
}

int InputWidth(const std::string& name) {
  if (name == "other_log_duration" || name == "other_log_amplitude" || name == "other_phase") {
    return kNumAngles - 1;  // the other angles, in angle order
  }
  return 1;
}

int InputDims(const std::vector<std::string>& inputs) {
  int width = 0;
  for (const auto& name : inputs) width += InputWidth(name);
  return width;
}

Status ValidateTrainingOptions(const TrainingOptions& o) {
  if (o.inputs.empty()) return InvalidInput("", "the model needs at least one input");
  for (const std::string& name : o.inputs) {
    const auto& known = KnownInputNames();
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      return InvalidInput("", "unknown model input '" + name + "'", "use one of: " + list);
    }
    if (std::count(o.inputs.begin(), o.inputs.end(), name) > 1) {
      return InvalidInput("", "model input '" + name + "' is listed twice");
    }
  }
  if (!(o.logistic_l2 > 0) || !std::isfinite(o.logistic_l2)) {
    return InvalidInput("", "logistic_l2 must be finite and > 0");
  }
  if (o.duration_components < 1 || o.amplitude_components < 1 || o.input_components < 1) {
    return InvalidInput("", "mixture component counts must be >= 1");
  }
  if (!(o.shrinkage_samples >= 0) || o.min_samples_per_component < 1 ||
      !(o.covariance_floor_relative > 0)) {
    return InvalidInput("",
                        "shrinkage_samples must be >= 0, min_samples_per_component >= 1 "
                        "and covariance_floor_relative > 0");
  }
  if (!(o.segmentation.min_excursion_rad > 0)) {
    return InvalidInput("", "segmentation min_excursion_rad must be > 0");
  }
  return Status::Ok();
}

}  // namespace headwarp::model
