// The JSON of model files (docs/model.md): VecJson / GmmJson write vectors and mixtures,
// ModelJsonReader reads fields back, naming the path of every missing or malformed field in
// its error ("model.angles[yaw].states[1].samples is missing"). Internal to synth/model.
#pragma once

#include <cmath>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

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

class ModelJsonReader {
 public:
  explicit ModelJsonReader(std::string what) : what_(std::move(what)) {}

  Result<const nlohmann::json*> Field(const nlohmann::json& obj, const std::string& key,
                                      const std::string& path) {
    if (!obj.is_object()) return Bad(path, "is not an object");
    auto it = obj.find(key);
    if (it == obj.end()) return Bad(path + "." + key, "is missing");
    return &*it;
  }
  Result<double> Number(const nlohmann::json& obj, const std::string& key,
                        const std::string& path) {
    HW_ASSIGN_OR_RETURN(const nlohmann::json* v, Field(obj, key, path));
    return ToNumber(*v, path + "." + key);
  }
  Result<double> ToNumber(const nlohmann::json& v, const std::string& path) {
    if (!v.is_number()) return Bad(path, "is not a number (non-finite numbers are invalid)");
    const double d = v.get<double>();
    if (!std::isfinite(d)) return Bad(path, "is not finite");
    return d;
  }
  Result<std::string> String(const nlohmann::json& obj, const std::string& key,
                             const std::string& path) {
    HW_ASSIGN_OR_RETURN(const nlohmann::json* v, Field(obj, key, path));
    if (!v->is_string()) return Bad(path + "." + key, "is not a string");
    return v->get<std::string>();
  }
  Result<Eigen::VectorXd> Vector(const nlohmann::json& v, const std::string& path, int size) {
    if (!v.is_array()) return Bad(path, "is not an array");
    if (size >= 0 && static_cast<int>(v.size()) != size) {
      return Bad(path,
                 "has " + std::to_string(v.size()) + " values, expected " + std::to_string(size));
    }
    Eigen::VectorXd out(static_cast<int>(v.size()));
    for (size_t i = 0; i < v.size(); ++i) {
      HW_ASSIGN_OR_RETURN(out[static_cast<int>(i)],
                          ToNumber(v[i], path + "[" + std::to_string(i) + "]"));
    }
    return out;
  }
  Result<gmm::Gmm> Gmm(const nlohmann::json& obj, const std::string& key, const std::string& path,
                       int expected_dims) {
    HW_ASSIGN_OR_RETURN(const nlohmann::json* g, Field(obj, key, path));
    const std::string p = path + "." + key;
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
    auto gm = gmm::Gmm::Create(std::move(w), std::move(mu), std::move(cov), what_ + ": " + p);
    if (!gm.ok()) {
      return InvalidInput(what_, gm.status().message(), "retrain the model (headwarp train)");
    }
    return gm;
  }
  Status Bad(const std::string& path, const std::string& problem) {
    return InvalidInput(what_, path + " " + problem,
                        "the model file is damaged or not a headwarp model; retrain it");
  }

 private:
  std::string what_;
};

}  // namespace headwarp::model
