// Measurement: the base of measurement kinds that an estimator's core does not handle itself
// (feature observations of a camera frame, range or contact events, ...). Estimators hand them
// to their plugins, which dynamic_cast to the kinds they consume.
#pragma once

#include <string>
#include <vector>

#include "vikd/core/types.h"

namespace vikd {

class Measurement {
 public:
  virtual ~Measurement() = default;
  virtual Timestamp time_ns() const = 0;
  /// Short name of the kind ("features", ...), for counters and messages.
  virtual std::string kind() const = 0;
};

/// The feature observations of one camera image (features.csv rows of one timestamp and camera,
/// or a FeatureTracker frame): what the vision plugin consumes.
class FeatureFrame : public Measurement {
 public:
  Timestamp t_ns = 0;
  int camera_id = 0;
  std::vector<FeatureObservation> features;
  Timestamp time_ns() const override { return t_ns; }
  std::string kind() const override { return "features"; }
};

}  // namespace vikd
