// The learned model's model.yaml (ReadDisplacementModelYaml).
#include <cmath>

#include "fuzz_target.h"
#include "vikd/learning/displacement_network.h"

VIKD_FUZZ_TARGET(model_yaml) {
  using vikd::fuzz::Expect;
  const std::string path = vikd::fuzz::WriteInput(data, size, "model.yaml");
  vikd::fuzz::RunReader("model_yaml", [&] {
    const vikd::DisplacementModelInfo info = vikd::ReadDisplacementModelYaml(path);
    Expect(std::isfinite(info.window_s) && info.window_s > 0.0, "bad window_s");
    Expect(std::isfinite(info.rate_hz) && info.rate_hz > 0.0, "bad rate_hz");
    Expect(info.samples >= 2, "bad samples");
    Expect(std::isfinite(info.log_sigma_min) && std::isfinite(info.log_sigma_max) &&
               info.log_sigma_min < info.log_sigma_max,
           "bad log_sigma_clamp");
    Expect(info.sigma_scale.allFinite() && info.sigma_scale.minCoeff() > 0.0, "bad sigma_scale");
    Expect(info.error_correlation_s.allFinite() && info.error_correlation_s.minCoeff() >= 0.0,
           "bad error_correlation_s");
  });
  return 0;
}
