// Measurement: the base of measurement kinds that an estimator's core does not handle itself
// (feature observations of a camera frame, range or contact events, ...). Estimators hand them
// to their plugins, which dynamic_cast to the kinds they consume.
#pragma once

#include <string>

#include "vikd/core/types.h"

namespace vikd {

class Measurement {
 public:
  virtual ~Measurement() = default;
  virtual Timestamp time_ns() const = 0;
  /// Short name of the kind ("features", ...), for counters and messages.
  virtual std::string kind() const = 0;
};

}  // namespace vikd
