// features.csv (ReadFeaturesCsv): repeated timestamps allowed, (camera, track) unique per time.
#include <set>
#include <utility>

#include "fuzz_target.h"
#include "vikd/io/sequence.h"

VIKD_FUZZ_TARGET(features_csv) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "features.csv");
  vikd::fuzz::RunReader("features_csv", [&] {
    const std::vector<vikd::FeatureObservation> features = vikd::ReadFeaturesCsv(path);
    for (size_t i = 0; i < features.size(); ++i) {
      const vikd::FeatureObservation& f = features[i];
      Expect(f.uv.allFinite(), "non-finite pixel");
      Expect(f.camera_id >= 0, "negative camera id");
      Expect(i == 0 || f.t_ns >= features[i - 1].t_ns, "timestamps decrease");
    }
  });
  return 0;
}
