// vikd_simulate's severity flags (docs/simulator.md "Severity"): --slip_speed_scale and
// --sink_scale multiply the slip peak-speed and sink-depth ranges, --board_slip_rate_hz and
// --board_slip_speed_scale set the board slips ("Board slips"), --render_images renders cam0/,
// --pillars puts pillars into the room ("Pillars");
// the program is run from the build tree and its files read back.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "test_paths.h"
#include "vikd/io/sequence.h"
#include "vikd/simulation/scenario.h"

namespace vikd {
namespace {

namespace fs = std::filesystem;

// The events of `type` in a 30 s sequence simulated with `flags`: their smallest and largest
// magnitude and their count.
struct Range {
  double lo = 1e9, hi = 0.0;
  int n = 0;
};

Range Events(const std::string& scenario, const std::string& flags, const std::string& type) {
  const std::string binary = std::string(VIKD_BINARY_DIR) + "/apps/vikd_simulate";
  const std::string out = testing::TempDir("simulate_cli_" + scenario);
  const std::string cmd = binary + " --scenario=" + scenario +
                          " --duration_s=30 --seed=5 --camera=false --progress=off --overwrite " +
                          flags + " --out=" + out + " > /dev/null";
  Range r;
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Sequence seq = ReadSequence(out);
  for (const FootEvent& e : seq.events) {
    if (e.type != type) continue;
    r.lo = std::min(r.lo, e.magnitude);
    r.hi = std::max(r.hi, e.magnitude);
    ++r.n;
  }
  fs::remove_all(out);
  return r;
}

TEST(SimulateCli, SeverityFlagsScaleSlipsAndSinks) {
  if (!fs::exists(std::string(VIKD_BINARY_DIR) + "/apps/vikd_simulate")) {
    GTEST_SKIP() << "vikd_simulate not built";
  }
  const sim::TerrainOptions defaults;
  const Range slip1 = Events("slippery", "", "slip");
  const Range slip3 = Events("slippery", "--slip_speed_scale=3", "slip");
  ASSERT_GT(slip1.n, 10);
  ASSERT_GT(slip3.n, 10);
  EXPECT_GE(slip1.lo, defaults.min_slip_speed_mps);
  EXPECT_LE(slip1.hi, defaults.max_slip_speed_mps);
  EXPECT_GE(slip3.lo, 3 * defaults.min_slip_speed_mps - 1e-9);
  EXPECT_LE(slip3.hi, 3 * defaults.max_slip_speed_mps + 1e-9);
  EXPECT_GT(slip3.hi, defaults.max_slip_speed_mps);  // the range really moved

  const Range sink1 = Events("soft", "", "sink");
  const Range sink2 = Events("soft", "--sink_scale=2", "sink");
  ASSERT_GT(sink1.n, 10);
  ASSERT_GT(sink2.n, 10);
  EXPECT_LE(sink1.hi, defaults.max_sink_m + 1e-9);
  EXPECT_GE(sink2.lo, 2 * defaults.min_sink_m - 1e-9);
  EXPECT_LE(sink2.hi, 2 * defaults.max_sink_m + 1e-9);
  EXPECT_GT(sink2.hi, defaults.max_sink_m);
}

TEST(SimulateCli, BoardSlipFlagsSetTheRateAndSpeeds) {
  if (!fs::exists(std::string(VIKD_BINARY_DIR) + "/apps/vikd_simulate")) {
    GTEST_SKIP() << "vikd_simulate not built";
  }
  const sim::TerrainOptions defaults;
  EXPECT_EQ(Events("slippery", "", "board_slip").n, 0) << "off by default";
  const Range b1 = Events("slippery", "--board_slip_rate_hz=1", "board_slip");
  const Range b2 =
      Events("slippery", "--board_slip_rate_hz=1 --board_slip_speed_scale=2", "board_slip");
  ASSERT_GE(b1.n, 3);
  EXPECT_EQ(b2.n, b1.n) << "the speed scale changes speeds, not when slides happen";
  EXPECT_GE(b1.lo, defaults.min_board_slip_speed_mps);
  EXPECT_LE(b1.hi, defaults.max_board_slip_speed_mps);
  EXPECT_GE(b2.lo, 2 * defaults.min_board_slip_speed_mps - 1e-9);
  EXPECT_GT(b2.hi, defaults.max_board_slip_speed_mps);
  EXPECT_EQ(Events("soft", "--board_slip_rate_hz=1", "board_slip").n, 0) << "only on slippery";
}

// Slips 3x the default push a foot out of its leg's reach (here LF_FOOT at 38 s): the program
// refuses to write joint data of a stretched, singular leg.
TEST(SimulateCli, AFootOutOfReachIsAnErrorNotASequence) {
  const std::string binary = std::string(VIKD_BINARY_DIR) + "/apps/vikd_simulate";
  if (!fs::exists(binary)) GTEST_SKIP() << "vikd_simulate not built";
  const std::string out = testing::TempDir("simulate_cli_reach");
  const std::string log = out + ".log";
  const std::string cmd = binary +
                          " --scenario=slippery --duration_s=120 --seed=6201 --camera=false "
                          "--progress=off --overwrite --slip_speed_scale=3 --out=" +
                          out + " > " + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1);
  std::ifstream in(log);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("left its leg's workspace"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(out + "/joints.csv"));
  fs::remove_all(out);
  fs::remove(log);
}

// --render_images writes cam0/ (a PNG per frame and data.csv) instead of features.csv, and
// --overwrite replaces it; without the camera the flag is refused.
TEST(SimulateCli, RenderImagesWritesCam0InsteadOfTracks) {
  const std::string binary = std::string(VIKD_BINARY_DIR) + "/apps/vikd_simulate";
  if (!fs::exists(binary)) GTEST_SKIP() << "vikd_simulate not built";
  const std::string out = testing::TempDir("simulate_cli_render");
  const std::string cmd = binary +
                          " --scenario=flat --duration_s=1 --seed=5 --render_images --progress=off "
                          "--overwrite --out=" +
                          out + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << "again, with --overwrite: " << cmd;
  const Sequence seq = ReadSequence(out);
  EXPECT_FALSE(seq.HasFeatures());
  EXPECT_FALSE(fs::exists(out + "/features.csv"));
  ASSERT_EQ(seq.images.size(), 21u);  // 20 Hz, t = 0 … 1 s
  EXPECT_EQ(seq.images[20].t_ns, 1000000000);
  EXPECT_TRUE(fs::is_regular_file(seq.images[20].image_path));
  EXPECT_NE(std::find(seq.info.tags.begin(), seq.info.tags.end(), "rendered"), seq.info.tags.end());
  fs::remove_all(out);
  const std::string no_camera = binary +
                                " --scenario=flat --duration_s=1 --render_images --camera=false "
                                "--progress=off --out=" +
                                out + " > /dev/null 2>&1";
  const int status = std::system(no_camera.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
  fs::remove_all(out);
}

// --pillars: the count in sequence.yaml and the tag; refused for the mine and out of range.
TEST(SimulateCli, PillarsAreCountedAndRefusedWhereTheyCannotStand) {
  const std::string binary = std::string(VIKD_BINARY_DIR) + "/apps/vikd_simulate";
  if (!fs::exists(binary)) GTEST_SKIP() << "vikd_simulate not built";
  const std::string out = testing::TempDir("simulate_cli_pillars");
  auto run = [&](const std::string& flags) {
    const std::string cmd = binary + " --duration_s=10 --seed=5 --progress=off --overwrite " +
                            flags + " --out=" + out + " > /dev/null 2>&1";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  ASSERT_EQ(run("--scenario=flat --pillars=5"), 0);
  const Sequence seq = ReadSequence(out);
  EXPECT_NE(seq.info.description.find(", 5 pillars,"), std::string::npos) << seq.info.description;
  EXPECT_NE(std::find(seq.info.tags.begin(), seq.info.tags.end(), "pillars"), seq.info.tags.end());
  ASSERT_EQ(run("--scenario=flat"), 0);
  EXPECT_EQ(ReadSequence(out).info.description.find("pillars"), std::string::npos);
  EXPECT_EQ(run("--scenario=mine --pillars=2"), 2);
  EXPECT_EQ(run("--scenario=flat --pillars=65"), 2);
  EXPECT_EQ(run("--scenario=flat --pillars=-1"), 2);
  fs::remove_all(out);
}

}  // namespace
}  // namespace vikd
