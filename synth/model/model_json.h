// The JSON of model files (docs/model.md): VecJson / GmmJson write vectors and mixtures,
// ModelJsonReader reads fields back, naming the path of every missing or malformed field in
// its error ("model.angles[yaw].states[1].samples is missing"). Internal to synth/model.
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/json_reader.h"
#include "core/status.h"
#include "synth/gmm/gmm.h"

namespace headwarp::model {

inline nlohmann::json VecJson(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

inline nlohmann::json GmmJson(const gmm::Gmm& g) {
  nlohmann::json j;
  j["dims"] = g.dims();
  nlohmann::json comps = nlohmann::json::array();
  for (int k = 0; k < g.num_components(); ++k) {
    nlohmann::json c;
    c["weight"] = g.weights()[k];
    c["mean"] = VecJson(g.means()[k]);
    nlohmann::json cov = nlohmann::json::array();
    for (int r = 0; r < g.dims(); ++r) cov.push_back(VecJson(g.covariances()[k].row(r)));
    c["covariance"] = cov;
    comps.push_back(c);
  }
  j["components"] = comps;
  return j;
}

// The model file's reader: JsonReader (core/json_reader.h) with the model's advice, and
// the model file's GMM layout.
class ModelJsonReader : public JsonReader<nlohmann::json> {
 public:
  explicit ModelJsonReader(std::string what)
      : JsonReader(std::move(what),
                   "the model file is damaged or not a headwarp model; retrain it") {}

  // {"dims": d, "components": [{"weight", "mean", "covariance"}, ...]}
  Result<gmm::Gmm> Gmm(const nlohmann::json& obj, const std::string& key, const std::string& path,
                       int expected_dims) {
    HW_ASSIGN_OR_RETURN(const nlohmann::json* g, Field(obj, key, path));
    const std::string p = path + "." + key;
    HW_RETURN_IF_ERROR(Keys(*g, p, {"dims", "components"}));
    HW_ASSIGN_OR_RETURN(double dims_d, Number(*g, "dims", p));
    const int dims = static_cast<int>(dims_d);
    if (dims != expected_dims) {
      return Bad(p + ".dims",
                 "is " + std::to_string(dims) + ", expected " + std::to_string(expected_dims));
    }
    HW_ASSIGN_OR_RETURN(const nlohmann::json* comps, Field(*g, "components", p));
    if (!comps->is_array() || comps->empty()) return Bad(p + ".components", "is empty");
    std::vector<double> w;
    std::vector<Eigen::VectorXd> mu;
    std::vector<Eigen::MatrixXd> cov;
    for (size_t k = 0; k < comps->size(); ++k) {
      const std::string cp = p + ".components[" + std::to_string(k) + "]";
      const nlohmann::json& c = (*comps)[k];
      HW_RETURN_IF_ERROR(Keys(c, cp, {"weight", "mean", "covariance"}));
      HW_ASSIGN_OR_RETURN(double wk, Number(c, "weight", cp));
      HW_ASSIGN_OR_RETURN(const nlohmann::json* m, Field(c, "mean", cp));
      HW_ASSIGN_OR_RETURN(Eigen::VectorXd mk, Vector(*m, cp + ".mean", dims));
      HW_ASSIGN_OR_RETURN(const nlohmann::json* s, Field(c, "covariance", cp));
      if (!s->is_array() || static_cast<int>(s->size()) != dims) {
        return Bad(cp + ".covariance",
                   "is not a " + std::to_string(dims) + "x" + std::to_string(dims) + " matrix");
      }
      Eigen::MatrixXd sk(dims, dims);
      for (int r = 0; r < dims; ++r) {
        HW_ASSIGN_OR_RETURN(Eigen::VectorXd row,
                            Vector((*s)[r], cp + ".covariance[" + std::to_string(r) + "]", dims));
        sk.row(r) = row.transpose();
      }
      w.push_back(wk);
      mu.push_back(mk);
      cov.push_back(sk);
    }
    auto gm = gmm::Gmm::Create(std::move(w), std::move(mu), std::move(cov), file() + ": " + p);
    if (!gm.ok()) {
      return InvalidInput(file(), gm.status().message(), "retrain the model (headwarp train)");
    }
    return gm;
  }
};

}  // namespace headwarp::model
