// vikd_evaluate and apps/plot_results.py end to end: exit codes, messages and output files.
//
// The programs are run from the build tree (VIKD_BINARY_DIR/apps/vikd_evaluate) and the source
// tree; a test skips when the program (or Debian's python3-matplotlib) is absent. Build the
// vikd_evaluate target before running these tests so that the binary is current.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "evaluation_test_util.h"
#include "test_paths.h"
#include "vikd/evaluation/evaluate.h"

namespace vikd::evaluation {
namespace {

using ::testing::HasSubstr;
using testing::MakeSpiral;
using testing::ReadTextFile;
using testing::RunCommand;
using testing::WriteTextFile;

constexpr Timestamp kMs = 1000000;

class EvaluateCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    binary_ = std::string(VIKD_BINARY_DIR) + "/apps/vikd_evaluate";
    if (!std::filesystem::exists(binary_)) {
      GTEST_SKIP() << binary_ << " is not built (cmake --build ... --target vikd_evaluate)";
    }
    dir_ = vikd::testing::TempDir("eval_cli");
    reference_ = MakeSpiral(600, 10 * kMs);  // 6 s, ~20 m
    Sim3 S;
    S.R = testing::Rz(0.7).toRotationMatrix();
    S.t = Eigen::Vector3d(3, -1, 0.2);
    estimate_ = ApplyAlignment(S, reference_);
    WriteEurocTrajectory(reference_, Path("groundtruth.csv"));
    WriteTumTrajectory(estimate_, Path("est.tum"));
  }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  // Runs vikd_evaluate with `args`; stdout and stderr go to out.txt and err.txt.
  int Run(const std::string& args) const {
    return RunCommand(binary_ + " " + args + " > " + Path("out.txt") + " 2> " + Path("err.txt"));
  }
  std::string Out() const { return ReadTextFile(Path("out.txt")); }
  std::string Err() const { return ReadTextFile(Path("err.txt")); }

  std::string binary_;
  std::string dir_;
  Trajectory reference_;
  Trajectory estimate_;
};

TEST_F(EvaluateCliTest, EvaluatesAndWritesJsonRpeCsvAndTheAlignedEstimate) {
  ASSERT_EQ(Run("--reference=" + Path("groundtruth.csv") + " --estimate=" + Path("est.tum") +
                " --rpe_delta_m=2 --json_out=" + Path("m.json") + " --rpe_out=" + Path("rpe.csv") +
                " --aligned_out=" + Path("aligned.tum")),
            0)
      << Err();
  EXPECT_THAT(Out(), HasSubstr("[euroc] (600 poses)"));
  EXPECT_THAT(Out(), HasSubstr("[tum] (600 poses)"));
  EXPECT_THAT(Out(), HasSubstr("\nAPE "));
  const Json json = Json::parse(ReadTextFile(Path("m.json")));
  EXPECT_LT(json["ape"]["max"].get<double>(), 1e-9);
  EXPECT_EQ(json["ape"]["n"], 600);
  EXPECT_GE(json["rpe"]["n"].get<int>(), 8);
  EXPECT_EQ(json["alignment"]["method"], "se3");
  EXPECT_THAT(ReadTextFile(Path("rpe.csv")), HasSubstr("#distance_m,t_s,error_m\n"));
  const Trajectory aligned = ReadTumTrajectory(Path("aligned.tum"));
  ASSERT_EQ(aligned.size(), 600u);
  EXPECT_TRUE(aligned.poses[300].p.isApprox(reference_.poses[300].p, 1e-9));
}

TEST_F(EvaluateCliTest, BadInputExitsNonZeroWithFileLineAndField) {
  WriteTextFile(Path("bad.tum"),
                "1.0 0 0 0 0 0 0 1\n"
                "# comment\n"
                "2.0 nan 0 0 0 0 0 1\n");
  EXPECT_EQ(Run("--reference=" + Path("groundtruth.csv") + " --estimate=" + Path("bad.tum")), 1);
  EXPECT_THAT(Err(), HasSubstr("bad.tum:3: field 'tx': expected a finite number, got 'nan'"));
  EXPECT_EQ(Run("--reference=" + Path("missing.csv") + " --estimate=" + Path("est.tum")), 1);
  EXPECT_THAT(Err(), HasSubstr("missing.csv: cannot open"));
}

TEST_F(EvaluateCliTest, RepeatedTimestampsAreDroppedWithAWarningAndAJsonCount) {
  // A reference with one exact duplicate row (as TUM's fr2_desk_groundtruth.txt has) and one
  // row repeating a timestamp with another pose: evo reads both; so does vikd_evaluate.
  std::vector<std::string> lines;  // lines[k] is line k + 1; line 1 is the header
  std::istringstream in(ReadTextFile(Path("est.tum")));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  lines.insert(lines.begin() + 4, lines[3]);  // line 5 repeats line 4
  const std::string t9 = lines[8].substr(0, lines[8].find(' '));
  lines.insert(lines.begin() + 9, t9 + " 100 100 100 0 0 0 1");  // line 10: line 9's time
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  WriteTextFile(Path("dup.tum"), text);
  ASSERT_EQ(Run("--reference=" + Path("dup.tum") + " --estimate=" + Path("est.tum") +
                " --rpe_delta_m=2 --json_out=" + Path("m.json")),
            0)
      << Err();
  EXPECT_THAT(Err(), HasSubstr("warning: " + Path("dup.tum") +
                               ": dropped 1 exact duplicate row(s) (same timestamp and pose as "
                               "the row before; first at line 5, same as line 4)"));
  EXPECT_THAT(Err(), HasSubstr("dropped 1 row(s) repeating the previous timestamp"));
  const Json json = Json::parse(ReadTextFile(Path("m.json")));
  EXPECT_EQ(json["dropped_duplicate_rows"]["reference"]["exact"], 1);
  EXPECT_EQ(json["dropped_duplicate_rows"]["reference"]["conflicting"], 1);
  EXPECT_EQ(json["dropped_duplicate_rows"]["estimate"]["exact"], 0);
  EXPECT_EQ(json["association"]["reference_poses"], 600);
  EXPECT_LT(json["ape"]["max"].get<double>(), 1e-9);  // the kept rows are the right ones
}

TEST_F(EvaluateCliTest, BadFlagsExitNonZero) {
  const std::string files =
      " --reference=" + Path("groundtruth.csv") + " --estimate=" + Path("est.tum");
  EXPECT_EQ(Run(files + " --align=4dof"), 1);
  EXPECT_THAT(Err(), HasSubstr("--align=4dof: expected se3, sim3, posyaw, origin or none"));
  EXPECT_EQ(Run(files + " --rpe_pairs_from=both"), 1);
  EXPECT_THAT(Err(), HasSubstr("--rpe_pairs_from=both"));
  EXPECT_EQ(Run(files + " --rpe_delta_m=0"), 1);
  EXPECT_THAT(Err(), HasSubstr("rpe_delta_m must be finite and > 0"));
  EXPECT_EQ(Run(files + " --format=bag"), 1);
  EXPECT_THAT(Err(), HasSubstr("--format=bag"));
  EXPECT_EQ(Run("--estimate=" + Path("est.tum")), 1);
  EXPECT_THAT(Err(), HasSubstr("--reference=FILE is required"));
  EXPECT_EQ(Run(files + " stray_argument"), 1);
  EXPECT_THAT(Err(), HasSubstr("unexpected argument 'stray_argument'"));
}

TEST_F(EvaluateCliTest, TooShortForTheRpeDeltaIsAnError) {
  EXPECT_EQ(Run("--reference=" + Path("groundtruth.csv") + " --estimate=" + Path("est.tum") +
                " --rpe_delta_m=1000 --json_out=" + Path("m.json")),
            1);
  EXPECT_THAT(Err(), HasSubstr("no RPE pairs"));
  EXPECT_FALSE(std::filesystem::exists(Path("m.json")));
}

TEST_F(EvaluateCliTest, KittiFilesNeedTheFormatFlagAndAreAssociatedByIndex) {
  WriteKittiTrajectory(reference_, Path("gt.txt"));
  WriteKittiTrajectory(estimate_, Path("est.txt"));
  const std::string files = " --reference=" + Path("gt.txt") + " --estimate=" + Path("est.txt");
  EXPECT_EQ(Run(files), 1);
  EXPECT_THAT(Err(), HasSubstr("gt.txt:1: expected 8 whitespace-separated fields"));
  EXPECT_THAT(Err(), HasSubstr("use --format=kitti"));
  ASSERT_EQ(Run(files + " --format=kitti --rpe_delta_m=2"), 0) << Err();
  EXPECT_THAT(Out(), HasSubstr("600 pose pairs (by index)"));
  // --reference_format overrides --format for the reference only.
  ASSERT_EQ(Run(" --reference=" + Path("groundtruth.csv") + " --estimate=" + Path("est.txt") +
                " --format=kitti --reference_format=euroc --rpe_delta_m=2"),
            0)
      << Err();
}

class PlotResultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (RunCommand("/usr/bin/python3 -c 'import matplotlib, numpy' > /dev/null 2>&1") != 0) {
      GTEST_SKIP() << "/usr/bin/python3 with numpy and matplotlib is not available";
    }
    script_ = vikd::testing::SourcePath("apps/plot_results.py");
    dir_ = vikd::testing::TempDir("eval_plot");
  }
  std::string Path(const std::string& name) const { return dir_ + "/" + name; }
  int Run(const std::string& args) const {
    return RunCommand("/usr/bin/python3 " + script_ + " " + args + " > " + Path("out.txt") +
                      " 2> " + Path("err.txt"));
  }
  std::string script_;
  std::string dir_;
};

TEST_F(PlotResultsTest, WritesTheThreePlots) {
  const Trajectory gt = MakeSpiral(1000, 10 * kMs);
  Trajectory est = gt;
  for (size_t k = 0; k < est.size(); ++k)
    est.poses[k].p.x() += 0.001 * static_cast<double>(k) * 0.1;
  WriteTumTrajectory(gt, Path("gt.tum"));
  WriteTumTrajectory(est, Path("est.tum"));
  EvaluationOptions options;
  options.rpe_delta_m = 2.0;
  WriteRpeCsv(Evaluate(gt, est, options).rpe_pairs, Path("rpe.csv"));
  const Timestamp t0 = gt.poses.front().t_ns;
  WriteTextFile(Path("terrain.csv"), "#t_start_ns,t_end_ns,terrain\n" + std::to_string(t0) + "," +
                                         std::to_string(t0 + 3000 * kMs) + ",rigid\n" +
                                         std::to_string(t0 + 3000 * kMs) + "," +
                                         std::to_string(t0 + 6000 * kMs) + ",slippery\n" +
                                         std::to_string(t0 + 6000 * kMs) + "," +
                                         std::to_string(t0 + 9000 * kMs) + ",soft\n");
  ASSERT_EQ(Run("--out " + Path("plots") + " --reference " + Path("gt.tum") +
                " --estimate FG-IK=" + Path("est.tum") + " --terrain " + Path("terrain.csv") +
                " --rpe FG-IK=" + Path("rpe.csv")),
            0)
      << ReadTextFile(Path("err.txt"));
  for (const char* png : {"xyz_vs_time.png", "trajectory_xy.png", "rpe_vs_distance.png"}) {
    const std::string path = Path(std::string("plots/") + png);
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    EXPECT_GT(std::filesystem::file_size(path), 20000u) << path;
    EXPECT_EQ(ReadTextFile(path).substr(1, 3), "PNG") << path;
  }
}

TEST_F(PlotResultsTest, AnRpeFileWithoutPairsIsSkippedWithAWarning) {
  WriteTextFile(Path("gt.tum"), "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n3 1 1 0 0 0 0 1\n");
  WriteTextFile(Path("rpe.csv"), "#distance_m,t_s,error_m\n");
  ASSERT_EQ(Run("--out " + Path("p") + " --reference " + Path("gt.tum") +
                " --estimate A=" + Path("gt.tum") + " --rpe A=" + Path("rpe.csv")),
            0)
      << ReadTextFile(Path("err.txt"));
  EXPECT_THAT(ReadTextFile(Path("err.txt")), HasSubstr("rpe.csv: no RPE pairs, not plotted"));
  EXPECT_TRUE(std::filesystem::exists(Path("p/xyz_vs_time.png")));
  EXPECT_FALSE(std::filesystem::exists(Path("p/rpe_vs_distance.png")));
}

TEST_F(PlotResultsTest, BadInputAndArgumentsExitNonZero) {
  WriteTextFile(Path("gt.tum"), "1 0 0 0 0 0 0 1\n2 1 0 0 0 0 0 1\n");
  WriteTextFile(Path("bad.tum"), "1 0 0 0 0 0 0 1\n2 x 0 0 0 0 0 1\n");
  EXPECT_EQ(Run("--out " + Path("p") + " --reference " + Path("gt.tum") +
                " --estimate A=" + Path("bad.tum")),
            1);
  EXPECT_THAT(ReadTextFile(Path("err.txt")), HasSubstr("bad.tum:2: expected numbers"));
  EXPECT_EQ(Run("--out " + Path("p") + " --reference " + Path("gt.tum") + " --estimate " +
                Path("gt.tum")),
            2);
  EXPECT_THAT(ReadTextFile(Path("err.txt")), HasSubstr("expected NAME=PATH"));
  EXPECT_EQ(Run("--out " + Path("p") + " --reference " + Path("missing.tum") +
                " --estimate A=" + Path("gt.tum")),
            1);
  EXPECT_THAT(ReadTextFile(Path("err.txt")), HasSubstr("missing.tum: cannot open"));
}

}  // namespace
}  // namespace vikd::evaluation
