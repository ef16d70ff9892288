#include "synth/gmm/gmm_json.h"

#include <utility>
#include <vector>

namespace headwarp::gmm {

using nlohmann::json;

namespace {

json VectorJson(const Eigen::VectorXd& v) {
  json a = json::array();
  for (int i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

}  // namespace

json GmmToJson(const Gmm& g) {
  json j;
  j["dims"] = g.dims();
  json comps = json::array();
  for (int k = 0; k < g.num_components(); ++k) {
    json c;
    c["weight"] = g.weights()[static_cast<size_t>(k)];
    c["mean"] = VectorJson(g.means()[static_cast<size_t>(k)]);
    json cov = json::array();
    for (int r = 0; r < g.dims(); ++r) {
      cov.push_back(VectorJson(g.covariances()[static_cast<size_t>(k)].row(r).transpose()));
    }
    c["covariance"] = cov;
    comps.push_back(c);
  }
  j["components"] = comps;
  return j;
}

Result<Gmm> GmmFromJson(const JsonReader<json>& rd, const json& obj, const std::string& key,
                        const std::string& path, int expected_dims) {
  HW_ASSIGN_OR_RETURN(const json* g, rd.Field(obj, key, path));
  const std::string p = path + "." + key;
  HW_RETURN_IF_ERROR(rd.Keys(*g, p, {"dims", "components"}));
  HW_ASSIGN_OR_RETURN(const double dims_d, rd.Number(*g, "dims", p));
  const int dims = static_cast<int>(dims_d);
  if (dims != expected_dims) {
    return rd.Bad(p + ".dims",
                  "is " + std::to_string(dims) + ", expected " + std::to_string(expected_dims));
  }
  HW_ASSIGN_OR_RETURN(const json* comps, rd.Field(*g, "components", p));
  if (!comps->is_array() || comps->empty()) return rd.Bad(p + ".components", "is empty");
  std::vector<double> w;
  std::vector<Eigen::VectorXd> mu;
  std::vector<Eigen::MatrixXd> cov;
  for (size_t k = 0; k < comps->size(); ++k) {
    const std::string cp = p + ".components[" + std::to_string(k) + "]";
    const json& c = (*comps)[k];
    HW_RETURN_IF_ERROR(rd.Keys(c, cp, {"weight", "mean", "covariance"}));
    HW_ASSIGN_OR_RETURN(const double wk, rd.Number(c, "weight", cp));
    HW_ASSIGN_OR_RETURN(const json* m, rd.Field(c, "mean", cp));
    HW_ASSIGN_OR_RETURN(Eigen::VectorXd mk, rd.Vector(*m, cp + ".mean", dims));
    HW_ASSIGN_OR_RETURN(const json* s, rd.Field(c, "covariance", cp));
    if (!s->is_array() || static_cast<int>(s->size()) != dims) {
      return rd.Bad(cp + ".covariance",
                    "is not a " + std::to_string(dims) + "x" + std::to_string(dims) + " matrix");
    }
    Eigen::MatrixXd sk(dims, dims);
    for (int r = 0; r < dims; ++r) {
      HW_ASSIGN_OR_RETURN(Eigen::VectorXd row,
                          rd.Vector((*s)[static_cast<size_t>(r)],
                                    cp + ".covariance[" + std::to_string(r) + "]", dims));
      sk.row(r) = row.transpose();
    }
    w.push_back(wk);
    mu.push_back(std::move(mk));
    cov.push_back(std::move(sk));
  }
  // No `what` for Create: rd.Bad names the file and the field once.
  auto gm = Gmm::Create(std::move(w), std::move(mu), std::move(cov), "");
  if (!gm.ok()) return rd.Bad(p, "is not a valid mixture: " + gm.status().message());
  return gm;
}

}  // namespace headwarp::gmm
