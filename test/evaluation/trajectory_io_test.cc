// Trajectory readers and writers: round trips, exact timestamps, and bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>

#include "evaluation_test_util.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/evaluation/trajectory.h"

namespace vikd::evaluation {
namespace {

using ::testing::HasSubstr;
using ::testing::ThrowsMessage;
using testing::WriteTextFile;

Trajectory RandomTrajectory(size_t n, bool timestamps) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  Trajectory trajectory;
  trajectory.has_timestamps = timestamps;
  for (size_t k = 0; k < n; ++k) {
    StampedPose pose;
    // Nanosecond stamps that a double of seconds could not hold exactly.
    pose.t_ns = timestamps ? 1403636579763555527 + static_cast<Timestamp>(k) * 4999999
                           : static_cast<Timestamp>(k) * 1000000000;
    pose.p = Eigen::Vector3d(u(rng), u(rng), u(rng));
    pose.q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    trajectory.poses.push_back(pose);
  }
  return trajectory;
}

class TrajectoryIoTest : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = vikd::testing::TempDir("eval_io"); }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  std::string Write(const std::string& name, const std::string& content) const {
    WriteTextFile(Path(name), content);
    return Path(name);
  }
  std::string dir_;
};

TEST(ParseSecondsToNsTest, ParsesDecimalSecondsExactlyToTheNanosecond) {
  Timestamp t = 0;
  ASSERT_TRUE(ParseSecondsToNs("1403636579.763555527", &t));
  EXPECT_EQ(t, 1403636579763555527);
  ASSERT_TRUE(ParseSecondsToNs("0.5", &t));
  EXPECT_EQ(t, 500000000);
  ASSERT_TRUE(ParseSecondsToNs("+3", &t));
  EXPECT_EQ(t, 3000000000);
  ASSERT_TRUE(ParseSecondsToNs("-0.000000001", &t));
  EXPECT_EQ(t, -1);
  ASSERT_TRUE(ParseSecondsToNs(".5", &t));
  EXPECT_EQ(t, 500000000);
  ASSERT_TRUE(ParseSecondsToNs("5.", &t));
  EXPECT_EQ(t, 5000000000);
  ASSERT_TRUE(ParseSecondsToNs("1.2e3", &t));
  EXPECT_EQ(t, 1200000000000);
  ASSERT_TRUE(ParseSecondsToNs("1403636579763555527E-9", &t));
  EXPECT_EQ(t, 1403636579763555527);
  ASSERT_TRUE(ParseSecondsToNs("0000.000", &t));
  EXPECT_EQ(t, 0);
}

TEST(ParseSecondsToNsTest, RoundsHalfAwayFromZeroBelowOneNanosecond) {
  Timestamp t = 0;
  ASSERT_TRUE(ParseSecondsToNs("1.0000000005", &t));
  EXPECT_EQ(t, 1000000001);
  ASSERT_TRUE(ParseSecondsToNs("1.00000000049", &t));
  EXPECT_EQ(t, 1000000000);
  ASSERT_TRUE(ParseSecondsToNs("-1.0000000005", &t));
  EXPECT_EQ(t, -1000000001);
  ASSERT_TRUE(ParseSecondsToNs("4e-10", &t));
  EXPECT_EQ(t, 0);
  ASSERT_TRUE(ParseSecondsToNs("5e-10", &t));
  EXPECT_EQ(t, 1);
}

TEST(ParseSecondsToNsTest, RejectsNonNumbersAndOutOfRange) {
  Timestamp t = 0;
  for (const char* bad : {"", "nan", "inf", "-inf", "1.2.3", "abc", "1e", "1e+", "0x10", "1 ", " 1",
                          "1,5", "e5", ".", "-", "1e400", "9300000000", "--1"}) {
    EXPECT_FALSE(ParseSecondsToNs(bad, &t)) << "'" << bad << "'";
  }
}

TEST(FormatSecondsTest, WritesNineExactDecimals) {
  EXPECT_EQ(FormatSeconds(0), "0.000000000");
  EXPECT_EQ(FormatSeconds(1), "0.000000001");
  EXPECT_EQ(FormatSeconds(-1), "-0.000000001");
  EXPECT_EQ(FormatSeconds(1403636579763555527), "1403636579.763555527");
  EXPECT_EQ(FormatSeconds(-2500000000), "-2.500000000");
  EXPECT_EQ(FormatSeconds(std::numeric_limits<Timestamp>::min()), "-9223372036.854775808");
}

TEST_F(TrajectoryIoTest, TumRoundTripIsExact) {
  const Trajectory written = RandomTrajectory(50, true);
  WriteTumTrajectory(written, Path("a.tum"));
  const Trajectory read = ReadTumTrajectory(Path("a.tum"));
  ASSERT_EQ(read.size(), written.size());
  EXPECT_TRUE(read.has_timestamps);
  EXPECT_EQ(read.name, Path("a.tum"));
  for (size_t k = 0; k < read.size(); ++k) {
    EXPECT_EQ(read.poses[k].t_ns, written.poses[k].t_ns);
    EXPECT_EQ(read.poses[k].p, written.poses[k].p);  // shortest round-trip digits
    EXPECT_TRUE(read.poses[k].q.coeffs().isApprox(written.poses[k].q.coeffs(), 1e-15));
  }
  // Reading and writing again gives the same text.
  WriteTumTrajectory(read, Path("b.tum"));
  EXPECT_EQ(testing::ReadTextFile(Path("a.tum")), testing::ReadTextFile(Path("b.tum")));
}

TEST_F(TrajectoryIoTest, TumAcceptsCommentsBlankLinesTabsAndCrlf) {
  const std::string path = Write("c.tum",
                                 "# timestamp tx ty tz qx qy qz qw\n"
                                 "\n"
                                 "1.0 0 0 0 0 0 0 1\r\n"
                                 "   # an indented comment\n"
                                 "2.5\t1   2 3\t0 0 0.7071067811865476 0.7071067811865476\n"
                                 "   \n");
  const Trajectory t = ReadTumTrajectory(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.poses[0].t_ns, 1000000000);
  EXPECT_EQ(t.poses[1].t_ns, 2500000000);
  EXPECT_EQ(t.poses[1].p, Eigen::Vector3d(1, 2, 3));
  // qx qy qz qw order: 90° about z.
  EXPECT_NEAR(t.poses[1].q.angularDistance(testing::Rz(1.5707963267948966)), 0.0, 1e-12);
}

TEST_F(TrajectoryIoTest, TumBadInputNamesFileLineAndField) {
  struct Case {
    std::string content;
    std::string message;
  };
  const std::string ok = "1.0 0 0 0 0 0 0 1\n";
  const std::vector<Case> cases = {
      {"2.0 0 0 0 0 0 0 1\n" + ok, ":2: field 't': timestamp 1.000000000 s goes backwards"},
      {"1.0 0 0 0 0 0 1\n", ":1: expected 8 whitespace-separated fields"},
      {"1 0 0 0 1 0 0 0 1 0 0 0\n", "(a KITTI file? use --format=kitti)"},
      {"1,0,0,0,0,0,0,1\n", "(a CSV file? use --format=euroc)"},
      {ok + "2.0 0 nan 0 0 0 0 1\n", ":2: field 'ty': expected a finite number, got 'nan'"},
      {"1.0 0 0 inf 0 0 0 1\n", ":1: field 'tz': expected a finite number, got 'inf'"},
      {"1.0 0 0 0 0 0 abc 1\n", ":1: field 'qz': expected a number, got 'abc'"},
      {"1.0 0 0 0 0 0 0 0\n", ":1: field 'qx qy qz qw': expected a unit quaternion, got norm 0"},
      {"1.0 0 0 0 0 0 0 1.5\n", "expected a unit quaternion, got norm 1.5"},
      {"1.0.0 0 0 0 0 0 0 1\n", ":1: field 't': expected a finite time in seconds"},
      {"nan 0 0 0 0 0 0 1\n", ":1: field 't'"},
      {"# only a comment\n\n", "bad.tum: no poses in the file"},
  };
  for (const Case& c : cases) {
    const std::string path = Write("bad.tum", c.content);
    EXPECT_THAT([&] { ReadTumTrajectory(path); }, ThrowsMessage<InputError>(HasSubstr(c.message)))
        << c.content;
  }
  EXPECT_THAT([&] { ReadTumTrajectory(Path("missing.tum")); },
              ThrowsMessage<InputError>(HasSubstr("missing.tum: cannot open")));
}

// Numbers as the CSV reader parses them (found in the review for fuzz/trajectory_*): a subnormal
// that FormatDouble writes reads back (it used to be "expected a number"), a second sign does
// not.
TEST_F(TrajectoryIoTest, SubnormalNumbersReadBackAndDoubleSignsAreRejected) {
  Trajectory t;
  t.poses.resize(2);
  t.poses[1].t_ns = 1000000000;
  t.poses[0].p.x() = std::numeric_limits<double>::denorm_min();
  t.poses[1].p.y() = -2.5e-310;
  for (TrajectoryFormat format :
       {TrajectoryFormat::kTum, TrajectoryFormat::kEuroc, TrajectoryFormat::kKitti}) {
    const std::string path = Path("subnormal." + ToString(format));
    WriteTrajectory(t, path, format);
    const Trajectory back = ReadTrajectory(path, format);
    ASSERT_EQ(back.size(), 2u) << ToString(format);
    EXPECT_EQ(back.poses[0].p.x(), std::numeric_limits<double>::denorm_min());
    EXPECT_EQ(back.poses[1].p.y(), -2.5e-310);
  }
  const std::string path = Write("signs.tum", "1.0 +-1 0 0 0 0 0 1\n");
  EXPECT_THAT([&] { ReadTumTrajectory(path); },
              ThrowsMessage<InputError>(HasSubstr(":1: field 'tx': expected a number, got '+-1'")));
}

// Foreign trajectory files are read as evo reads them: evo checks neither order nor repeats
// (evo/tools/file_interface.py); its nearest-time association takes the earlier of equal stamps.
TEST_F(TrajectoryIoTest, AnExactDuplicateRowIsDroppedAndCounted) {
  // Line 3 repeats line 2 exactly (the case of TUM's fr2_desk_groundtruth.txt).
  const std::string path = Write("dup.tum",
                                 "# t tx ty tz qx qy qz qw\n"
                                 "1.0 0 0 0 0 0 0 1\n"
                                 "1.5 1 2 3 0 0 0 1\n"
                                 "1.5 1 2 3 0 0 0 1\n"
                                 "2.0 2 2 3 0 0 0 1\n");
  const Trajectory t = ReadTumTrajectory(path);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t.poses[1].t_ns, 1500000000);
  EXPECT_EQ(t.poses[2].t_ns, 2000000000);
  EXPECT_EQ(t.dropped.exact, 1u);
  EXPECT_EQ(t.dropped.conflicting, 0u);
  EXPECT_EQ(t.dropped.first_exact_line, 4);
  EXPECT_EQ(t.dropped.first_exact_kept_line, 3);
  EXPECT_THAT(DroppedRowsWarning(t),
              HasSubstr("dup.tum: dropped 1 exact duplicate row(s) (same timestamp and pose as "
                        "the row before; first at line 4, same as line 3)"));
  EXPECT_NO_THROW(ValidateTrajectory(t));
  // EuRoC CSV files are read the same way.
  const std::string csv = Write("dup.csv",
                                "#t_ns,px,py,pz,qw,qx,qy,qz\n"
                                "1,0,0,0,1,0,0,0\n"
                                "1,0,0,0,1,0,0,0\n"
                                "2,0,0,0,1,0,0,0\n");
  const Trajectory e = ReadEurocTrajectory(csv);
  EXPECT_EQ(e.size(), 2u);
  EXPECT_EQ(e.dropped.exact, 1u);
}

TEST_F(TrajectoryIoTest, AConflictingDuplicateKeepsTheEarlierRowAndIsCounted) {
  // Line 3 has line 2's timestamp and another position: the earlier row is kept, as evo's
  // association (argmin over |Δt|, first index on a tie) never uses the later one.
  const std::string path = Write("conflict.tum",
                                 "1.0 0 0 0 0 0 0 1\n"
                                 "1.5 1 2 3 0 0 0 1\n"
                                 "1.5 1 2 3.5 0 0 0 1\n"
                                 "2.0 2 2 3 0 0 0 1\n");
  const Trajectory t = ReadTumTrajectory(path);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t.poses[1].p, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(t.dropped.exact, 0u);
  EXPECT_EQ(t.dropped.conflicting, 1u);
  EXPECT_EQ(t.dropped.first_conflicting_line, 3);
  EXPECT_EQ(t.dropped.first_conflicting_kept_line, 2);
  EXPECT_DOUBLE_EQ(t.dropped.max_conflict_m, 0.5);
  EXPECT_THAT(DroppedRowsWarning(t),
              HasSubstr("conflict.tum: dropped 1 row(s) repeating the previous timestamp with a "
                        "different pose, keeping the earlier row"));
  EXPECT_THAT(DroppedRowsWarning(t), HasSubstr("largest position difference 0.5 m"));
  // Decreasing timestamps are still an error: association needs time order.
  EXPECT_THAT([&] { ReadTumTrajectory(Write("b.tum", "2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n")); },
              ThrowsMessage<InputError>(HasSubstr("goes backwards")));
  // Nothing dropped: no warning.
  EXPECT_EQ(DroppedRowsWarning(ReadTumTrajectory(Write("ok.tum", "1.0 0 0 0 0 0 0 1\n"))), "");
}

TEST_F(TrajectoryIoTest, TumErrorCarriesFileLineAndFieldAccessors) {
  const std::string path = Write("e.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 0 x 0 0 0 1\n");
  try {
    ReadTumTrajectory(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.field(), "tz");
  }
}

TEST_F(TrajectoryIoTest, KittiRoundTripHasNoTimestamps) {
  const Trajectory written = RandomTrajectory(20, false);
  WriteKittiTrajectory(written, Path("a.kitti"));
  const Trajectory read = ReadKittiTrajectory(Path("a.kitti"));
  ASSERT_EQ(read.size(), written.size());
  EXPECT_FALSE(read.has_timestamps);
  for (size_t k = 0; k < read.size(); ++k) {
    EXPECT_EQ(read.poses[k].t_ns, static_cast<Timestamp>(k) * 1000000000);
    EXPECT_EQ(read.poses[k].p, written.poses[k].p);
    EXPECT_NEAR(read.poses[k].q.angularDistance(written.poses[k].q), 0.0, 1e-12);
  }
}

TEST_F(TrajectoryIoTest, KittiReadsRowMajorMatrix) {
  // R = Rz(90°), t = (1, 2, 3).
  const std::string path = Write("r.kitti", "0 -1 0 1 1 0 0 2 0 0 1 3\n");
  const Trajectory t = ReadKittiTrajectory(path);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t.poses[0].p, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(t.poses[0].q.angularDistance(testing::Rz(1.5707963267948966)), 0.0, 1e-12);
}

TEST_F(TrajectoryIoTest, KittiBadInput) {
  EXPECT_THAT([&] { ReadKittiTrajectory(Write("b.kitti", "2 0 0 0 0 2 0 0 0 0 2 0\n")); },
              ThrowsMessage<InputError>(HasSubstr(":1: field 'r00..r22': expected a rotation")));
  EXPECT_THAT([&] { ReadKittiTrajectory(Write("b.kitti", "-1 0 0 0 0 1 0 0 0 0 1 0\n")); },
              ThrowsMessage<InputError>(HasSubstr("det = -1")));
  EXPECT_THAT([&] { ReadKittiTrajectory(Write("b.kitti", "1.0 0 0 0 0 0 0 1\n")); },
              ThrowsMessage<InputError>(HasSubstr("(a TUM file? use --format=tum)")));
  EXPECT_THAT([&] { ReadKittiTrajectory(Write("b.kitti", "1 0 0 0 0 1 0 inf 0 0 1 0\n")); },
              ThrowsMessage<InputError>(HasSubstr(":1: field 'ty': expected a finite number")));
}

TEST_F(TrajectoryIoTest, EurocRoundTrip) {
  const Trajectory written = RandomTrajectory(30, true);
  WriteEurocTrajectory(written, Path("gt.csv"));
  const Trajectory read = ReadEurocTrajectory(Path("gt.csv"));
  ASSERT_EQ(read.size(), written.size());
  for (size_t k = 0; k < read.size(); ++k) {
    EXPECT_EQ(read.poses[k].t_ns, written.poses[k].t_ns);
    EXPECT_EQ(read.poses[k].p, written.poses[k].p);
    EXPECT_TRUE(read.poses[k].q.coeffs().isApprox(written.poses[k].q.coeffs(), 1e-15));
  }
  EXPECT_EQ(testing::ReadTextFile(Path("gt.csv")).substr(0, 28), "#t_ns,px,py,pz,qw,qx,qy,qz\n1");
}

TEST_F(TrajectoryIoTest, EurocVikdHeaderWithExtraColumnsAndQuaternionWFirst) {
  const std::string path = Write("gt.csv",
                                 "#t_ns,px,py,pz,qw,qx,qy,qz,vx,vy,vz,bgx,bgy,bgz,bax,bay,baz\n"
                                 "1000,1,2,3,0,1,0,0,0,0,0,0,0,0,0,0,0\n"
                                 "2000, 4, 5, 6, 1, 0, 0, 0, 0,0,0,0,0,0,0,0,0\n");
  const Trajectory t = ReadEurocTrajectory(path);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t.poses[0].t_ns, 1000);
  // A comment before the header is not mistaken for it.
  EXPECT_EQ(
      ReadEurocTrajectory(Write("c.csv", "# made by vikd, v0.1\n" + testing::ReadTextFile(path)))
          .size(),
      2u);
  EXPECT_EQ(t.poses[0].p, Eigen::Vector3d(1, 2, 3));
  // qw = 0, qx = 1: 180° about x.
  EXPECT_NEAR(std::abs(t.poses[0].q.x()), 1.0, 1e-15);
  EXPECT_EQ(t.poses[1].p, Eigen::Vector3d(4, 5, 6));
  EXPECT_NEAR(t.poses[1].q.w(), 1.0, 1e-15);
}

TEST_F(TrajectoryIoTest, EurocOriginalHeaderIsAccepted) {
  const std::string path = Write(
      "data.csv",
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
      "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
      "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
      "b_a_RS_S_z [m s^-2]\n"
      "1403715524907143168,0.515356,1.996773,0.971104,0.161996,0.789985,-0.205376,0.554528,"
      "-0.002276,-0.009616,-0.005214,-0.002153,0.020744,0.075806,-0.013337,0.103464,0.093086\n");
  const Trajectory t = ReadEurocTrajectory(path);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t.poses[0].t_ns, 1403715524907143168);
  EXPECT_NEAR(t.poses[0].q.w(), 0.161996, 1e-5);
}

TEST_F(TrajectoryIoTest, EurocBadInput) {
  const std::string header = "#t_ns,px,py,pz,qw,qx,qy,qz\n";
  EXPECT_THAT(
      [&] { ReadEurocTrajectory(Write("b.csv", "#t_ns,px,py,pz,qx,qy,qz,qw\n1,0,0,0,0,0,0,1\n")); },
      ThrowsMessage<InputError>(HasSubstr("b.csv:1: field 'header': expected the columns")));
  EXPECT_THAT(
      [&] { ReadEurocTrajectory(Write("b.csv", header + "1.5e9,0,0,0,1,0,0,0\n")); },
      ThrowsMessage<InputError>(HasSubstr(":2: field 't_ns': expected integer nanoseconds")));
  EXPECT_THAT(
      [&] { ReadEurocTrajectory(Write("b.csv", header + "1,0,0,0,1,0,0,0\n2,0,0,0,1,0,0,0,9\n")); },
      ThrowsMessage<InputError>(HasSubstr(":3: expected 8 fields like the first data row")));
  EXPECT_THAT(
      [&] { ReadEurocTrajectory(Write("b.csv", header + "5,0,0,0,1,0,0,0\n4,0,0,0,1,0,0,0\n")); },
      ThrowsMessage<InputError>(
          HasSubstr(":3: field 't_ns': timestamp 0.000000004 s goes backwards")));
  EXPECT_THAT(
      [&] { ReadEurocTrajectory(Write("b.csv", header + "5,0,0,0,1,0,0\n")); },
      ThrowsMessage<InputError>(HasSubstr(":2: expected at least 8 comma-separated fields")));
  EXPECT_THAT([&] { ReadEurocTrajectory(Write("b.csv", header + "5,0,0,,1,0,0,0\n")); },
              ThrowsMessage<InputError>(HasSubstr(":2: field 'pz': expected a number, got ''")));
  EXPECT_THAT([&] { ReadEurocTrajectory(Write("b.csv", header)); },
              ThrowsMessage<InputError>(HasSubstr("no poses")));
}

TEST(TrajectoryFormatTest, FromExtensionAndName) {
  EXPECT_EQ(FormatFromExtension("a/b.tum"), TrajectoryFormat::kTum);
  EXPECT_EQ(FormatFromExtension("x.TXT"), TrajectoryFormat::kTum);
  EXPECT_EQ(FormatFromExtension("seq/groundtruth.csv"), TrajectoryFormat::kEuroc);
  EXPECT_EQ(FormatFromExtension("00.kitti"), TrajectoryFormat::kKitti);
  EXPECT_THAT(
      [] { FormatFromExtension("noext"); },
      ThrowsMessage<InputError>(HasSubstr("noext: field 'format': cannot tell the format")));
  EXPECT_THAT([] { FormatFromExtension("dir.v1/file"); },
              ThrowsMessage<InputError>(HasSubstr("--format")));
  EXPECT_THAT([] { FormatFromExtension("a.bag"); }, ThrowsMessage<InputError>(HasSubstr("'bag'")));
  for (TrajectoryFormat f :
       {TrajectoryFormat::kTum, TrajectoryFormat::kKitti, TrajectoryFormat::kEuroc}) {
    TrajectoryFormat parsed;
    ASSERT_TRUE(ParseTrajectoryFormat(ToString(f), &parsed));
    EXPECT_EQ(parsed, f);
  }
  TrajectoryFormat parsed;
  EXPECT_FALSE(ParseTrajectoryFormat("TUM", &parsed));
  EXPECT_FALSE(ParseTrajectoryFormat("", &parsed));
}

TEST_F(TrajectoryIoTest, GenericReadAndWriteDispatchOnFormat) {
  const Trajectory written = RandomTrajectory(5, true);
  for (TrajectoryFormat f : {TrajectoryFormat::kTum, TrajectoryFormat::kEuroc}) {
    WriteTrajectory(written, Path("g." + ToString(f)), f);
    const Trajectory read = ReadTrajectory(Path("g." + ToString(f)), f);
    ASSERT_EQ(read.size(), 5u);
    EXPECT_EQ(read.poses[4].t_ns, written.poses[4].t_ns);
  }
}

TEST_F(TrajectoryIoTest, WritingToAnUnwritablePathThrows) {
  EXPECT_THAT([&] { WriteTumTrajectory(RandomTrajectory(2, true), Path("no/such/dir/a.tum")); },
              ThrowsMessage<InputError>(HasSubstr("cannot open for writing")));
}

TEST(ValidateTrajectoryTest, RejectsBadInMemoryTrajectories) {
  Trajectory t = RandomTrajectory(3, true);
  t.name = "mem";
  EXPECT_NO_THROW(ValidateTrajectory(t));
  Trajectory backwards = t;
  backwards.poses[2].t_ns = backwards.poses[1].t_ns;
  EXPECT_THAT([&] { ValidateTrajectory(backwards); },
              ThrowsMessage<InputError>(HasSubstr("mem: field 'poses[2].t_ns': timestamp")));
  Trajectory nan = t;
  nan.poses[0].p.y() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT([&] { ValidateTrajectory(nan); },
              ThrowsMessage<InputError>(HasSubstr("field 'poses[0].p': expected finite")));
  Trajectory not_unit = t;
  not_unit.poses[1].q.coeffs() *= 2.0;
  EXPECT_THAT(
      [&] { ValidateTrajectory(not_unit); },
      ThrowsMessage<InputError>(HasSubstr("field 'poses[1].q': expected a unit quaternion")));
  // Without timestamps, equal stamps are fine (KITTI).
  Trajectory kitti = t;
  kitti.has_timestamps = false;
  kitti.poses[2].t_ns = kitti.poses[1].t_ns;
  EXPECT_NO_THROW(ValidateTrajectory(kitti));
}

TEST(SharedDataTest, ReadsTheEurocV102GroundTruth) {
  VIKD_REQUIRE_SHARED("data/euroc_v1_02/groundtruth.csv");
  const Trajectory t = ReadTrajectory(vikd::testing::SharedPath("data/euroc_v1_02/groundtruth.csv"),
                                      FormatFromExtension("groundtruth.csv"));
  ASSERT_EQ(t.size(), 16702u);
  EXPECT_EQ(t.poses[0].t_ns, 1403715524907143168);
  EXPECT_EQ(t.poses[0].p, Eigen::Vector3d(0.515356, 1.996773, 0.971104));
  EXPECT_NEAR(t.poses[0].q.w(), 0.161996, 1e-5);
}

}  // namespace
}  // namespace vikd::evaluation
