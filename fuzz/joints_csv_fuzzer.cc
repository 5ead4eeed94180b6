// joints.csv (ReadJointsCsv): header groups q_/dq_/tau_, cell parsing, ranges, time order.
#include "fuzz_target.h"
#include "vikd/io/sequence.h"

VIKD_FUZZ_TARGET(joints_csv) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "joints.csv");
  vikd::fuzz::RunReader("joints_csv", [&] {
    const vikd::JointTable table = vikd::ReadJointsCsv(path);
    const auto n = static_cast<Eigen::Index>(table.names.size());
    Expect(n > 0, "ReadJointsCsv returned no joints");
    for (size_t i = 0; i < table.samples.size(); ++i) {
      const vikd::JointState& s = table.samples[i];
      Expect(s.q.size() == n, "q has the wrong size");
      Expect(s.dq.size() == (table.has_velocity ? n : 0), "dq has the wrong size");
      Expect(s.tau.size() == (table.has_torque ? n : 0), "tau has the wrong size");
      Expect(s.q.allFinite() && s.dq.allFinite() && s.tau.allFinite(), "non-finite joint value");
      Expect(i == 0 || s.t_ns > table.samples[i - 1].t_ns, "timestamps not increasing");
    }
  });
  return 0;
}
