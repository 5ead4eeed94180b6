// sequence.yaml (ReadSequenceYaml).
#include <cmath>

#include "fuzz_target.h"
#include "vikd/io/sequence.h"

VIKD_FUZZ_TARGET(sequence_yaml) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "sequence.yaml");
  vikd::fuzz::RunReader("sequence_yaml", [&] {
    const vikd::SequenceInfo info = vikd::ReadSequenceYaml(path);
    Expect(!info.name.empty() && !info.calibration.empty(), "empty name or calibration");
    Expect(std::isfinite(info.duration_s) && info.duration_s >= 0.0, "bad duration");
  });
  return 0;
}
