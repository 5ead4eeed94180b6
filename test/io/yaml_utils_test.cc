#include "vikd/io/yaml_utils.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "io_test_util.h"
#include "test_paths.h"
#include "vikd/core/so3.h"

namespace vikd {
namespace {

using ::vikd::testing::ExpectInputError;

const char* kDoc =
    "a: 1.5\n"           // 1
    "n: 7\n"             // 2
    "s: hello\n"         // 3
    "flag: true\n"       // 4
    "list: [1, 2, 3]\n"  // 5
    "names: [x, y]\n"    // 6
    "bad: 1.5x\n"        // 7
    "inf: .inf\n"        // 8
    "sub:\n"             // 9
    "  k: 2\n"           // 10
    "maps:\n"            // 11
    "  - {id: 0}\n"      // 12
    "  - {id: x}\n";     // 13

YamlMap Doc() { return YamlMap(LoadYamlString(kDoc, "c.yaml"), "c.yaml"); }

TEST(YamlMap, RequiredAndOptionalTypedFields) {
  const YamlMap m = Doc();
  EXPECT_EQ(m.Required<double>("a"), 1.5);
  EXPECT_EQ(m.Required<int>("n"), 7);
  EXPECT_EQ(m.Required<int64_t>("n"), 7);
  EXPECT_EQ(m.Required<std::string>("s"), "hello");
  EXPECT_TRUE(m.Required<bool>("flag"));
  EXPECT_EQ(m.Required<std::vector<double>>("list"), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(m.Required<std::vector<std::string>>("names"), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(m.Optional<double>("absent", 4.25), 4.25);
  EXPECT_EQ(m.Optional<double>("a", 4.25), 1.5);
  EXPECT_EQ(m.RequiredFixedList<int>("list", 3), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(m.OptionalFixedList<double>("absent", 2, {5, 6}), (std::vector<double>{5, 6}));
  EXPECT_EQ(m.RequiredMap("sub").Required<int>("k"), 2);
  EXPECT_EQ(m.Line("sub"), 10);  // a block map starts at its first key
  EXPECT_TRUE(m.Has("a"));
  EXPECT_FALSE(m.Has("zzz"));
  EXPECT_FALSE(m.OptionalMap("zzz").has_value());
}

TEST(YamlMap, ErrorsNameFileLineAndDottedField) {
  const YamlMap m = Doc();
  ExpectInputError([&] { m.Required<double>("missing"); }, "c.yaml", 1, "missing",
                   {"required field is missing", "a finite number"});
  ExpectInputError([&] { m.Required<double>("bad"); }, "c.yaml", 7, "bad",
                   {"expected a finite number, got '1.5x'"});
  ExpectInputError([&] { m.Required<double>("inf"); }, "c.yaml", 8, "inf", {"finite"});
  ExpectInputError([&] { m.Required<int>("a"); }, "c.yaml", 1, "a", {"expected an integer"});
  ExpectInputError([&] { m.Required<bool>("s"); }, "c.yaml", 3, "s", {"true or false"});
  ExpectInputError([&] { m.Required<double>("list"); }, "c.yaml", 5, "list", {"got a list"});
  ExpectInputError([&] { m.Required<std::vector<double>>("s"); }, "c.yaml", 3, "s",
                   {"expected a list"});
  ExpectInputError([&] { m.Required<std::vector<double>>("names"); }, "c.yaml", 6, "names[0]",
                   {"finite number"});
  ExpectInputError([&] { m.RequiredFixedList<double>("list", 4); }, "c.yaml", 5, "list",
                   {"list of 4 numbers, got 3"});
  ExpectInputError([&] { m.RequiredMap("sub").Required<double>("q"); }, "c.yaml", 10, "sub.q",
                   {"missing"});
  ExpectInputError([&] { m.RequiredMap("a"); }, "c.yaml", 1, "a", {"expected a map"});
  const std::vector<YamlMap> maps = m.RequiredMapList("maps");
  ASSERT_EQ(maps.size(), 2u);
  EXPECT_EQ(maps[0].Required<int>("id"), 0);
  ExpectInputError([&] { maps[1].Required<int>("id"); }, "c.yaml", 13, "maps[1].id", {"integer"});
  ExpectInputError(
      [&] {
        m.RejectUnknownKeys({"a", "n"});
      },
      "c.yaml", 3, "s", {"unknown field", "a, n"});
}

TEST(YamlFile, MalformedYamlNamesTheLine) {
  const std::string dir = vikd::testing::TempDir("yaml_malformed");
  const std::string path = dir + "/bad.yaml";
  vikd::testing::WriteFile(path, "a: 1\nb: [1, 2\nc: 3\n");
  try {
    LoadYamlFile(path);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_GE(e.line(), 2);
    EXPECT_THAT(e.what(), ::testing::HasSubstr("malformed YAML"));
  }
  ExpectInputError([&] { LoadYamlFile(dir + "/absent.yaml"); }, "absent.yaml", 0, "",
                   {"does not exist"});
  // A map where a scalar was expected at the root.
  ExpectInputError([&] { YamlMap(LoadYamlString("- 1\n- 2\n", "l.yaml"), "l.yaml"); }, "l.yaml", -1,
                   "", {"expected a map"});
}

TEST(YamlFile, OpenCvDirectiveIsIgnored) {
  const YAML::Node n = LoadYamlString("%YAML:1.0\nrate_hz: 200\n", "sensor.yaml");
  const YamlMap m(n, "sensor.yaml");
  EXPECT_EQ(m.Required<double>("rate_hz"), 200.0);
  EXPECT_EQ(m.Line("rate_hz"), 2);
}

TEST(RigidTransform, AcceptsRigidRejectsOthers) {
  const Eigen::Matrix3d R = so3::Exp(Eigen::Vector3d(0.3, -0.2, 1.1));
  std::vector<double> m(16, 0.0);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[4 * r + c] = R(r, c);
  }
  m[3] = 1.0;
  m[7] = -2.0;
  m[11] = 0.5;
  m[15] = 1.0;
  Eigen::Isometry3d T;
  std::string why;
  ASSERT_TRUE(RigidTransformFromRowMajor(m, &T, &why)) << why;
  EXPECT_EQ(RowMajor(T), m);  // bit-exact for an orthonormal input
  // Slightly off (1e-8): accepted and re-orthonormalized.
  std::vector<double> off = m;
  off[0] += 1e-8;
  ASSERT_TRUE(RigidTransformFromRowMajor(off, &T, &why)) << why;
  EXPECT_LT((T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-14);
  EXPECT_NEAR(T.linear()(0, 0), R(0, 0), 1e-8);
  // Far off: rejected.
  off[0] += 1e-3;
  EXPECT_FALSE(RigidTransformFromRowMajor(off, &T, &why));
  EXPECT_THAT(why, ::testing::HasSubstr("not orthonormal"));
  // Reflection.
  std::vector<double> mirror = m;
  for (int c = 0; c < 3; ++c) mirror[c] = -mirror[c];
  EXPECT_FALSE(RigidTransformFromRowMajor(mirror, &T, &why));
  EXPECT_THAT(why, ::testing::HasSubstr("det"));
  // Last row.
  std::vector<double> row = m;
  row[14] = 0.1;
  EXPECT_FALSE(RigidTransformFromRowMajor(row, &T, &why));
  EXPECT_THAT(why, ::testing::HasSubstr("last row"));
  EXPECT_FALSE(RigidTransformFromRowMajor(std::vector<double>(12, 0.0), &T, &why));
}

TEST(YamlWriting, QuotedStringsReadBack) {
  const std::string tricky = "a \"quoted\"\\ text\nwith: colon, comma\t# not a comment";
  const std::string doc = "s: " + YamlQuoted(tricky) +
                          "\nl: " + YamlFlowList(std::vector<double>{0.1, -1e-300, 3}) +
                          "\nn: " + YamlFlowList(std::vector<std::string>{"x", "y z"}) + "\n";
  const YamlMap m(LoadYamlString(doc, "w.yaml"), "w.yaml");
  EXPECT_EQ(m.Required<std::string>("s"), tricky);
  EXPECT_EQ(m.Required<std::vector<double>>("l"), (std::vector<double>{0.1, -1e-300, 3}));
  EXPECT_EQ(m.Required<std::vector<std::string>>("n"), (std::vector<std::string>{"x", "y z"}));
}

}  // namespace
}  // namespace vikd
