// The random-weight displacement fixtures of test/learning/fixtures, as the estimator tests use
// them.
#pragma once

#include <glog/logging.h>

#include <string>

#include "test_paths.h"
#include "vikd/learning/displacement_network.h"

namespace vikd {
namespace testing {

/// The two-mode mixture fixture (apps/train/make_fixture.py).
inline DisplacementNetworkOptions TinyModesNetworkOptions() {
  DisplacementNetworkOptions o;
  o.model_path = SourcePath("test/learning/fixtures/tiny_modes.onnx");
  return o;
}

/// The network's output on a level, still window (gyro 0, specific force (0, 0, 9.81) in the
/// heading frame): what every window of a level walk at constant velocity holds.
inline DisplacementMeasurement OutputOnALevelStillWindow(const DisplacementNetworkOptions& o) {
  DisplacementNetwork net(o);
  ImuWindow w;
  w.samples = net.info().samples;
  w.data.assign(6 * w.samples, 0.0f);
  for (int k = 0; k < w.samples; ++k) w.data[5 * w.samples + k] = 9.81f;
  DisplacementMeasurement m;
  std::string why;
  CHECK(net.Infer(w, &m, &why)) << why;
  return m;
}

}  // namespace testing
}  // namespace vikd
