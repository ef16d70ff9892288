#include "synth/motion/npy.h"

#include <gtest/gtest.h>

#include <fstream>

#include "core/file_util.h"
#include "tests/common/test_support.h"

namespace headwarp::motion {
namespace {

using ::headwarp::testing::TempDir;

bool Mentions(const Status& s, const std::string& needle) {
  return s.ToString().find(needle) != std::string::npos;
}

TEST(Npy, ReadsFloat64AndFloat32) {
  const std::vector<double> d = {1.5, -2.25, 3e-9, 4, 5, 6};
  auto a = ParseNpy(FormatNpyF8({2, 3}, d), "a.npy");
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->descr, "<f8");
  EXPECT_EQ(a->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a->data, d);
  const std::vector<float> f = {0.1f, -7.0f, 1e30f};
  auto b = ParseNpy(FormatNpyF4({3}, f), "b.npy");
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(b->size(), 3);
  EXPECT_EQ(b->data[0], static_cast<double>(0.1f));
  EXPECT_EQ(b->data[2], static_cast<double>(1e30f));
  auto lead = ParseNpy(FormatNpyF8({2, 3}, d), "a.npy", false, 2);
  ASSERT_TRUE(lead.ok()) << lead.status().ToString();
  EXPECT_EQ(lead->shape, (std::vector<int64_t>{2, 2}));
  EXPECT_EQ(lead->file_shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(lead->data, (std::vector<double>{1.5, -2.25, 4, 5}));
  auto lead32 = ParseNpy(FormatNpyF4({1, 3}, {0.1f, -7.0f, 1e30f}), "b.npy", false, 1);
  ASSERT_TRUE(lead32.ok());
  EXPECT_EQ(lead32->data, std::vector<double>{static_cast<double>(0.1f)});
  auto s = ParseNpy(FormatNpyF8({}, {30.0}), "scalar.npy");
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s->shape.empty());
  EXPECT_EQ(s->data, std::vector<double>{30.0});
}

TEST(Npy, EmptyArraysReadAsEmpty) {
  // No element to convert: an empty result with the file's shape (a copy into the empty
  // buffer was undefined behaviour, which UBSan reports).
  for (const auto& shape : std::vector<std::vector<int64_t>>{{0}, {3, 0}, {0, 3}}) {
    auto a = ParseNpy(FormatNpyF8(shape, {}), "e.npy");
    ASSERT_TRUE(a.ok()) << a.status().ToString();
    EXPECT_EQ(a->shape, shape);
    EXPECT_TRUE(a->data.empty());
    auto b = ParseNpy(FormatNpyF4(shape, {}), "e.npy", false, 1);
    ASSERT_TRUE(b.ok()) << b.status().ToString();
    EXPECT_TRUE(b->data.empty());
  }
}

TEST(Npy, IntegersOnlyWhenAllowed) {
  std::string raw = {30, 0, 0, 0};
  const std::string npy = FormatNpy("<i4", {}, raw);
  auto strict = ParseNpy(npy, "rate.npy");
  ASSERT_FALSE(strict.ok());
  EXPECT_TRUE(Mentions(strict.status(), "'<i4' is not read")) << strict.status().ToString();
  auto loose = ParseNpy(npy, "rate.npy", true);
  ASSERT_TRUE(loose.ok()) << loose.status().ToString();
  EXPECT_EQ(loose->data[0], 30.0);
  std::string neg = {static_cast<char>(0xfe), static_cast<char>(0xff), static_cast<char>(0xff),
                     static_cast<char>(0xff)};
  EXPECT_EQ(ParseNpy(FormatNpy("<i4", {}, neg), "n.npy", true)->data[0], -2.0);
}

TEST(Npy, StrictErrors) {
  const std::string eight(8, '\0');
  struct Case {
    std::string bytes;
    std::string needle;
  };
  const std::vector<Case> cases = {
      {"not numpy at all", "magic"},
      {FormatNpy(">f8", {1}, eight), "big-endian"},
      {FormatNpy("<f8", {1}, eight, true), "Fortran"},
      {FormatNpy("|O", {1}, eight), "'|O' is not read"},
      {FormatNpy("<U9", {1}, eight), "'<U9' is not read"},
      {FormatNpy("<f8", {2}, eight), "truncated .npy data"},
      {FormatNpy("<f8", {1}, eight + "x"), "bytes after"},
      {FormatNpyF8({4}, {1, 2, 3, 4}).substr(0, 40), "truncated .npy header"},
      {std::string("\x93NUMPY\x01\x00\x10\x00{'descr': '<f8'}", 26), "malformed"},
  };
  for (const Case& c : cases) {
    auto r = ParseNpy(c.bytes, "x.npz: poses");
    ASSERT_FALSE(r.ok()) << c.needle;
    EXPECT_TRUE(Mentions(r.status(), c.needle)) << r.status().ToString();
    EXPECT_TRUE(Mentions(r.status(), "x.npz: poses")) << r.status().ToString();
  }
}

TEST(Npz, WriteThenReadMembers) {
  TempDir dir;
  const auto path = dir / "m.npz";
  ASSERT_TRUE(WriteNpz(path, {{"poses", FormatNpyF8({2, 3}, {1, 2, 3, 4, 5, 6})},
                              {"mocap_frame_rate", FormatNpyF8({}, {60})}})
                  .ok());
  auto names = ListNpz(path);
  ASSERT_TRUE(names.ok()) << names.status().ToString();
  EXPECT_EQ(*names, (std::vector<std::string>{"poses", "mocap_frame_rate"}));
  auto p = ReadNpzArray(path, "poses");
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->data[5], 6.0);
  auto missing = ReadNpzArray(path, "trans");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(Mentions(missing.status(), "no array 'trans'"));
  EXPECT_TRUE(Mentions(missing.status(), "poses.npy"));
}

TEST(Npz, TruncatedArchiveIsAnError) {
  TempDir dir;
  const auto path = dir / "m.npz";
  std::vector<double> big(3000, 0.25);
  ASSERT_TRUE(WriteNpz(path, {{"poses", FormatNpyF8({1000, 3}, big)}}).ok());
  auto bytes = ReadFile(path);
  ASSERT_TRUE(bytes.ok());
  for (size_t keep : {bytes->size() / 2, bytes->size() - 10, size_t{3}}) {
    auto r = ReadNpzArrayFromMemory(std::string_view(*bytes).substr(0, keep), "cut.npz", "poses");
    ASSERT_FALSE(r.ok()) << keep;
    EXPECT_TRUE(Mentions(r.status(), "cut.npz")) << r.status().ToString();
  }
}

}  // namespace
}  // namespace headwarp::motion
