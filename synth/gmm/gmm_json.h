// A Gaussian mixture as JSON, the one layout of every headwarp file that holds one (the
// template model's duration, amplitude and input models, the frame-wise model's terms):
//
//   {"dims": d, "components": [{"weight": w, "mean": [d], "covariance": [[d] x d]}, ...]}
//
// Doubles are written by nlohmann-json with 17 significant digits, so a mixture read back is
// the one written, to the bit. The reader names the file and the field's path in every error
// (core/json_reader.h), rejects unknown keys, and checks the mixture (Gmm::Create).
//
//   j["gmm"] = gmm::GmmToJson(term.gmm);
//   HW_ASSIGN_OR_RETURN(term.gmm, gmm::GmmFromJson(reader, j, "gmm", "model.terms[0]", 3));
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/json_reader.h"
#include "core/status.h"
#include "synth/gmm/gmm.h"

namespace headwarp::gmm {

nlohmann::json GmmToJson(const Gmm& g);

// The mixture at obj[key] (path: where obj sits in the file), of `expected_dims` dimensions.
Result<Gmm> GmmFromJson(const JsonReader<nlohmann::json>& rd, const nlohmann::json& obj,
                        const std::string& key, const std::string& path, int expected_dims);

}  // namespace headwarp::gmm
