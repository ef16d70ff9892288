#include "core/csv.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace headwarp {
namespace {

TEST(CsvTest, ParsesHeaderRowsCommentsAndQuotes) {
  const auto t = ParseCsv(
      "# comment\ntime_s,rx,name\n0,1.5,\"a,b\"\n\n0.01,-2e-3,\"say \"\"hi\"\"\"\n", "c.csv");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->header, (std::vector<std::string>{"time_s", "rx", "name"}));
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[0][2], "a,b");
  EXPECT_EQ(t->rows[1][2], "say \"hi\"");
  EXPECT_EQ(t->line_numbers[1], 5);
  EXPECT_DOUBLE_EQ(*t->Number(1, 1), -2e-3);
}

TEST(CsvTest, ErrorsNameFileLineAndColumn) {
  const auto t = ParseCsv("a,b\n1,2\n3,x\n", "m.csv");
  ASSERT_TRUE(t.ok());
  const auto bad = t->Number(1, 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "m.csv:3: column 'b': 'x' is not a number");
  const auto nan = ParseCsv("a\nnan\n", "n.csv");
  EXPECT_FALSE(nan->Number(0, 0).ok());
  const auto missing = t->RequireColumn("rz");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("missing column 'rz'"), std::string::npos);
  EXPECT_FALSE(ParseCsv("", "e.csv").ok());
  EXPECT_FALSE(ParseCsv("a\n\"open\n", "q.csv").ok());
}

TEST(CsvTest, FormatDoubleRoundTripsExactly) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int i = 0; i < 10000; ++i) {
    const double v = u(rng) * std::pow(10.0, static_cast<int>(u(rng)));
    const auto t = ParseCsv("v\n" + FormatDouble(v) + "\n", "r.csv");
    EXPECT_EQ(*t->Number(0, 0), v);
  }
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(CsvField("a,b"), "\"a,b\"");
  EXPECT_EQ(CsvField("plain"), "plain");
}

}  // namespace
}  // namespace headwarp
