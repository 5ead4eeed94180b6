// groundtruth.csv (ReadGroundTruthCsv): pose, optional velocity and bias groups, unit quaternion.
#include <cmath>

#include "fuzz_target.h"
#include "vikd/io/sequence.h"

VIKD_FUZZ_TARGET(groundtruth_csv) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "groundtruth.csv");
  vikd::fuzz::RunReader("groundtruth_csv", [&] {
    const std::vector<vikd::GroundTruthState> gt = vikd::ReadGroundTruthCsv(path);
    for (size_t i = 0; i < gt.size(); ++i) {
      const vikd::GroundTruthState& s = gt[i];
      Expect(s.p_W.allFinite() && s.q_W.coeffs().allFinite() && s.v_W.allFinite() &&
                 s.b_g.allFinite() && s.b_a.allFinite(),
             "non-finite ground-truth value");
      Expect(std::abs(s.q_W.norm() - 1.0) <= 1e-9, "quaternion not normalised");
      Expect(i == 0 || s.t_ns > gt[i - 1].t_ns, "timestamps not increasing");
    }
  });
  return 0;
}
