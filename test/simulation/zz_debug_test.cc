#include <gtest/gtest.h>

#include <cstdio>

#include "test_paths.h"
#include "vikd/simulation/simulator.h"
namespace vikd::sim {
TEST(Debug, Print) {
  const char* sc = getenv("SC");
  if (!sc) GTEST_SKIP();
  SimulatorOptions o;
  o.urdf = vikd::testing::SourcePath("data/robots/anymal_c_class.urdf");
  ParseScenario(sc, &o.scenario.scenario);
  o.scenario.duration_s = atof(getenv("DUR"));
  o.scenario.seed = atoi(getenv("SEED"));
  if (getenv("WALK")) o.scenario.gait.type = GaitType::kWalk;
  const SimulationResult r = Simulate(o);
  for (const auto& s : r.truth.plan.segments)
    printf("%7.2f %7.2f %-9s cmd %5.2f %5.2f %5.2f stand %d\n", s.t_start, s.t_end,
           SegmentName(s.type), s.command.x(), s.command.y(), s.command.z(), s.stand);
  for (const auto& w : r.truth.gait.stands) printf("stand %.2f %.2f\n", w.t_start, w.t_end);
  for (const auto& p : r.truth.scene.terrain.patches())
    printf("patch %s %.2f %.2f\n", TerrainName(p.type), p.center.x(), p.center.y());
  for (const auto& f : r.truth.scene.terrain.features())
    printf("feature h %.2f %.2f %.2f\n", f.height, f.origin.x(), f.origin.y());
  printf("ik first %.3f %s maxerr %.3g\n", r.truth.stats.first_ik_failure_s, r.truth.stats.first_ik_failure_foot.c_str(), r.truth.stats.max_ik_error_m);
  if (getenv("T")) { double t = atof(getenv("T")); size_t k = size_t(t*400); for (int l=0;l<4;++l) { const BaseState st = r.truth.gait.base.Evaluate(t); Eigen::Vector3d pB = st.R_W_B.transpose()*(r.truth.feet_W[l][k]-st.p_W_B); printf("leg %d stance %d pB %.3f %.3f %.3f  pW %.3f %.3f %.3f ground %.3f base z %.3f pitch %.3f roll %.3f\n", l, r.truth.in_stance[l][k], pB.x(), pB.y(), pB.z(), r.truth.feet_W[l][k].x(), r.truth.feet_W[l][k].y(), r.truth.feet_W[l][k].z(), r.truth.scene.terrain.Height(st.p_W_B.head<2>()), st.p_W_B.z(), st.pitch, st.roll); } }
  printf("dist %.1f slips %d sinks %d feats/frame %.1f ik %d wall %.2f\n", r.truth.stats.distance_m,
         r.truth.stats.num_slips, r.truth.stats.num_sinks,
         double(r.truth.stats.num_features) / r.truth.stats.num_frames, r.truth.stats.ik_failures,
         r.truth.stats.wall_time_s);
}
}  // namespace vikd::sim
