// MotionReadOptionsFromKeys: every documented name reaches its field; unknown names and
// values that do not parse are refused with the file and the key.
#include "synth/motion/read_options.h"

#include <gtest/gtest.h>

namespace headwarp::motion {
namespace {

TEST(ReadOptionsTest, EveryNameSetsItsField) {
  const auto o = MotionReadOptionsFromKeys({{"head_joint", "Kopf"},
                                            {"ref_joint", "Brust"},
                                            {"forward", "-X"},
                                            {"declared_rate_hz", "59.94"},
                                            {"euler_order", "zyx"},
                                            {"angle_unit", "deg"},
                                            {"column_prefix", "head_"},
                                            {"head_markers", "h1,h2,h3"},
                                            {"body_markers", "b1,b2,b3,b4"},
                                            {"lowpass", "true"},
                                            {"lowpass_hz", "6"}},
                                           "study.json");
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  EXPECT_EQ(o->head_joint, "Kopf");
  EXPECT_EQ(o->ref_joint, "Brust");
  EXPECT_EQ(o->source_forward, "-X");
  EXPECT_DOUBLE_EQ(o->declared_rate_hz, 59.94);
  EXPECT_EQ(o->euler_order, "zyx");
  EXPECT_EQ(o->angle_unit, "deg");
  EXPECT_EQ(o->column_prefix, "head_");
  EXPECT_EQ(o->head_markers, (std::vector<std::string>{"h1", "h2", "h3"}));
  EXPECT_EQ(o->body_markers, (std::vector<std::string>{"b1", "b2", "b3", "b4"}));
  EXPECT_TRUE(o->lowpass);
  EXPECT_DOUBLE_EQ(o->lowpass_cutoff_hz, 6.0);
  // No keys: the importer's defaults.
  const auto d = MotionReadOptionsFromKeys({}, "study.json");
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->source_forward, MotionReadOptions{}.source_forward);
  EXPECT_FALSE(d->lowpass);
}

TEST(ReadOptionsTest, UnknownNamesAndBadValuesAreRefused) {
  auto o = MotionReadOptionsFromKeys({{"head_jiont", "Head"}}, "study.json");
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().ToString().find("study.json"), std::string::npos);
  EXPECT_NE(o.status().ToString().find("unknown motion_read key 'head_jiont'"), std::string::npos)
      << o.status().ToString();
  EXPECT_NE(o.status().ToString().find("head_joint"), std::string::npos) << "lists known keys";
  o = MotionReadOptionsFromKeys({{"lowpass_hz", "8 Hz"}}, "study.json");
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().ToString().find("motion_read.lowpass_hz is '8 Hz', not a number"),
            std::string::npos)
      << o.status().ToString();
  o = MotionReadOptionsFromKeys({{"lowpass", "yes"}}, "study.json");
  ASSERT_FALSE(o.ok());
  EXPECT_NE(o.status().ToString().find("true or false"), std::string::npos);
}

}  // namespace
}  // namespace headwarp::motion
