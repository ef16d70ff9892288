#include "synth/gmm/gmm_json.h"

#include <gtest/gtest.h>

#include <string>

namespace headwarp::gmm {
namespace {

using nlohmann::json;

Gmm FittedMixture() {
  // Awkward doubles (not short decimals) so that the round trip is tested to the bit.
  Eigen::MatrixXd x(300, 3);
  Rng rng(4);
  for (int i = 0; i < x.rows(); ++i) {
    for (int j = 0; j < 3; ++j) x(i, j) = (i % 2) * 3.0 + rng.Normal() / 3.0 + 0.1 * j;
  }
  GmmFitOptions o;
  o.num_components = 2;
  auto g = FitGmm(x, o);
  EXPECT_TRUE(g.ok()) << g.status().ToString();
  return *g;
}

TEST(GmmJsonTest, RoundTripIsBitIdenticalThroughText) {
  const Gmm g = FittedMixture();
  json file;
  file["m"] = GmmToJson(g);
  const json back = json::parse(file.dump(1));
  JsonReader<json> rd("g.json", "rewrite it");
  auto h = GmmFromJson(rd, back, "m", "model", 3);
  ASSERT_TRUE(h.ok()) << h.status().ToString();
  ASSERT_EQ(h->num_components(), g.num_components());
  for (int k = 0; k < g.num_components(); ++k) {
    EXPECT_EQ(h->weights()[k], g.weights()[k]);
    EXPECT_EQ(h->means()[k], g.means()[k]);
    EXPECT_EQ(h->covariances()[k], g.covariances()[k]);
  }
  EXPECT_EQ(GmmToJson(*h).dump(), GmmToJson(g).dump());
}

TEST(GmmJsonTest, ErrorsNameTheFileAndTheField) {
  const json good = json{{"m", GmmToJson(FittedMixture())}};
  JsonReader<json> rd("g.json", "rewrite it");
  auto error = [&](const json& j, int dims) {
    auto r = GmmFromJson(rd, j, "m", "model", dims);
    EXPECT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("g.json"), std::string::npos) << r.status().ToString();
    return r.ok() ? std::string() : r.status().message();
  };
  EXPECT_NE(error(good, 2).find("model.m.dims is 3, expected 2"), std::string::npos);
  json unknown = good;
  unknown["m"]["components"][1]["wieght"] = 1;
  EXPECT_NE(error(unknown, 3).find("model.m.components[1].wieght is not a known field"),
            std::string::npos);
  json short_mean = good;
  short_mean["m"]["components"][0]["mean"].erase(0);
  EXPECT_NE(error(short_mean, 3).find("model.m.components[0].mean has 2 values, expected 3"),
            std::string::npos);
  json indefinite = good;
  indefinite["m"]["components"][0]["covariance"][1][1] = -1.0;
  EXPECT_NE(error(indefinite, 3).find("model.m is not a valid mixture"), std::string::npos);
  // The file and the field once each, the weight as its shortest text.
  json negative = good;
  negative["m"]["components"][0]["weight"] = -1e300;
  const std::string msg = error(negative, 3);
  EXPECT_NE(msg.find("model.m is not a valid mixture: component 0 has weight -1e+300"),
            std::string::npos)
      << msg;
  EXPECT_EQ(msg.find("model.m"), msg.rfind("model.m")) << msg;
  EXPECT_EQ(msg.find("g.json"), msg.rfind("g.json")) << msg;
  EXPECT_NE(error(json{{"n", 1}}, 3).find("model.m is missing"), std::string::npos);
}

}  // namespace
}  // namespace headwarp::gmm
