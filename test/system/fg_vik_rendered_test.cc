// FG-VIK on rendered images: the simulator's renderer, the image front-end (with the gyro's
// rotation), the landmarks and the smoother together, as vikd_run runs a sequence with cam0/.
// Seeds 7615, 7616 and 7861 are used by no other test, training run or table.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "preset_runs.h"
#include "test_paths.h"
#include "vikd/core/error.h"
#include "vikd/evaluation/evaluate.h"
#include "vikd/runner/presets.h"
#include "vikd/simulation/renderer.h"
#include "vikd/simulation/simulator.h"

namespace vikd {
namespace {

namespace ev = evaluation;

// A simulated sequence whose camera is rendered into a temporary folder (features.csv dropped,
// as vikd_simulate --render_images does).
struct RenderedSequence {
  sim::SimulationResult result;
  std::string dir;
  ~RenderedSequence() { std::filesystem::remove_all(dir); }
};

void Render(sim::Scenario scenario, double duration_s, uint32_t seed,
            const sim::TerrainOptions* terrain, RenderedSequence* out) {
  sim::SimulatorOptions o;
  o.urdf = testing::SourcePath("data/robots/anymal_c_class.urdf");
  o.scenario.scenario = scenario;
  o.scenario.duration_s = duration_s;
  o.scenario.seed = seed;
  if (terrain != nullptr) o.scenario.terrain = *terrain;
  o.keep_sample_truth = false;
  out->result = sim::Simulate(o);
  out->dir = testing::TempDir("fg_vik_rendered_" + std::to_string(seed));
  out->result.sequence.images =
      sim::RenderSequenceImages(out->result, o, sim::RenderOptions{}, out->dir);
  out->result.sequence.features.clear();
}

using testing::Ape;
using testing::RunPreset;

// Position of the sample nearest to t (ground truth or estimate).
template <typename Samples, typename Position>
Eigen::Vector3d Nearest(const Samples& samples, Timestamp t, Position position) {
  size_t best = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (std::llabs(samples[i].t_ns - t) < std::llabs(samples[best].t_ns - t)) best = i;
  }
  return position(samples[best]);
}

// How far the estimate's displacement over [a, b] is from the true one [m].
double Drift(const Sequence& seq, const RunResult& r, double a_s, double b_s) {
  const Timestamp a = FromSeconds(a_s), b = FromSeconds(b_s);
  auto gt = [](const GroundTruthState& s) { return s.p_W; };
  auto est = [](const PoseSample& s) { return s.p; };
  const Eigen::Vector3d true_move =
      Nearest(seq.groundtruth, b, gt) - Nearest(seq.groundtruth, a, gt);
  const Eigen::Vector3d move = Nearest(r.final_G, b, est) - Nearest(r.final_G, a, est);
  return (move - true_move).norm();
}

// Board slips (the whole robot sliding on slippery patches) move the base while the legs report
// standing feet: leg odometry cannot see them, the camera can.
TEST(FgVikRendered, ImagesThroughTheFrontEndBeatLegsWhenTheRobotSlides) {
  sim::TerrainOptions terrain;
  terrain.board_slip_rate_hz = 0.5;
  RenderedSequence s;
  Render(sim::Scenario::kSlippery, 20.0, 7615, &terrain, &s);
  const Sequence& seq = s.result.sequence;
  const RunResult ik = RunPreset(seq, "FG-IK");
  const RunResult vik = RunPreset(seq, "FG-VIK");
  const EstimatorStatistics& st = vik.statistics;
  std::printf(
      "rendered slippery 20 s with board slips: APE FG-IK %.4f, FG-VIK %.4f m; front-end %.0f "
      "frames, median "
      "track %.0f frames, inliers %.3f, %.1f ms per frame; %.0f landmarks\n",
      Ape(seq, ik), Ape(seq, vik), st.Get("frontend_frames"),
      st.Get("frontend_median_track_length"), st.Get("frontend_inlier_ratio"),
      st.Get("frontend_mean_ms"), st.Get("plugins/vision.landmarks_triangulated"));
  EXPECT_EQ(st.Get("frontend_frames"), 401);
  EXPECT_EQ(st.Get("frontend_predicted_frames"), 400);  // KLT seeded by the gyro
  EXPECT_GT(st.Get("plugins/vision.landmarks_triangulated"), 200);
  for (const PoseSample& p : vik.final_G) ASSERT_TRUE(p.p.allFinite());
  EXPECT_LT(Ape(seq, vik), 0.2 * Ape(seq, ik));  // measured 0.0020 against 0.075 m
}

TEST(FgVikRendered, ABlackoutFallsBackToLegsAndVisionReturnsAfterIt) {
  // One 5 s blackout starting between 6 and 12 s.
  sim::TerrainOptions terrain;
  terrain.min_blackout_s = 5.0;
  terrain.max_blackout_s = 5.0;
  terrain.min_blackout_gap_s = 20.0;
  terrain.max_blackout_gap_s = 24.0;
  RenderedSequence s;
  Render(sim::Scenario::kMine, 24.0, 7616, &terrain, &s);
  const Sequence& seq = s.result.sequence;
  ASSERT_EQ(s.result.truth.scene.blackouts.size(), 1u);
  const sim::Blackout b = s.result.truth.scene.blackouts[0];
  const RunResult ik = RunPreset(seq, "FG-IK");
  const RunResult vik = RunPreset(seq, "FG-VIK");
  for (const PoseSample& p : vik.final_G) ASSERT_TRUE(p.p.allFinite());
  const double in_ik = Drift(seq, ik, b.t_start, b.t_end);
  const double in_vik = Drift(seq, vik, b.t_start, b.t_end);
  const double after_ik = Drift(seq, ik, b.t_end + 1.0, 23.0);
  const double after_vik = Drift(seq, vik, b.t_end + 1.0, 23.0);
  std::printf(
      "blackout %.1f-%.1f s: drift inside FG-IK %.4f, FG-VIK %.4f m; after FG-IK %.4f, FG-VIK "
      "%.4f m; APE FG-IK %.4f, FG-VIK %.4f m\n",
      b.t_start, b.t_end, in_ik, in_vik, after_ik, after_vik, Ape(seq, ik), Ape(seq, vik));
  // Inside, FG-VIK has only the IMU and the legs: it drifts like FG-IK, not worse.
  EXPECT_LT(in_vik, 2.0 * in_ik + 0.01);  // measured 0.017 against 0.015 m
  // After it, the front-end tracks again and the landmarks come back.
  EXPECT_LT(after_vik, after_ik + 0.005);  // 0.014 against 0.020 m
  EXPECT_GT(vik.statistics.Get("plugins/vision.landmarks_triangulated"), 100);
}

// The front-end thread (frontend_thread, the default) runs ahead of the smoother: the estimates
// and the front-end's statistics are bit-identical to tracking inline, with keyframe nodes too;
// an unreadable image is an error that names the file in both modes.
TEST(FgVikRendered, TheFrontEndThreadChangesOnlyTheClock) {
  RenderedSequence s;
  Render(sim::Scenario::kFlat, 4.0, 7861, nullptr, &s);
  Sequence& seq = s.result.sequence;
  EstimatorConfig threaded;
  std::string why;
  ASSERT_TRUE(MakePreset("FG-VIK", &threaded, &why)) << why;
  threaded.vision_keyframe_nodes = true;
  EstimatorConfig inline_config = threaded;
  inline_config.frontend_thread = false;
  const RunResult a = RunEstimator(seq, threaded);
  const RunResult b = RunEstimator(seq, inline_config);
  ASSERT_EQ(a.final_G.size(), b.final_G.size());
  ASSERT_GT(a.final_G.size(), 10u);
  for (size_t i = 0; i < a.final_G.size(); ++i) {
    ASSERT_EQ(a.final_G[i].t_ns, b.final_G[i].t_ns);
    ASSERT_EQ(a.final_G[i].p, b.final_G[i].p) << i;
    ASSERT_EQ(a.final_G[i].q.coeffs(), b.final_G[i].q.coeffs()) << i;
  }
  for (const char* key : {"frontend_frames", "frontend_tracks", "frontend_lost_klt",
                          "vision_node_frames", "plugins/vision.landmarks_triangulated"}) {
    EXPECT_EQ(a.statistics.Get(key), b.statistics.Get(key)) << key;
  }
  EXPECT_EQ(a.statistics.Get("frontend_frames"), 81);
  EXPECT_LT(a.statistics.Get("vision_node_frames"), 81);  // keyframes only
  // Keyframe nodes too get track segments, from the time limit (1.5 s) rather than the count.
  EXPECT_GT(a.statistics.Get("plugins/vision.tracks_split"), 0);
  EXPECT_EQ(a.statistics.Get("plugins/vision.tracks_split"),
            b.statistics.Get("plugins/vision.tracks_split"));
  // A broken image half-way through.
  const std::string broken = seq.images[40].image_path;
  std::ofstream(broken, std::ios::trunc) << "not a png";
  for (const EstimatorConfig* c : {&threaded, &inline_config}) {
    try {
      RunEstimator(seq, *c);
      ADD_FAILURE() << "a broken image was not reported";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(broken), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace vikd
