#include "vikd/legs/contact.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <cmath>

#include "vikd/core/error.h"

namespace vikd {

bool ContactOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!(probability_threshold >= 0.0 && probability_threshold <= 1.0)) {
    return fail("probability_threshold: expected a value in [0, 1]");
  }
  if (!std::isfinite(force_threshold_n)) return fail("force_threshold_n: expected a number");
  if (!(force_hysteresis_n >= 0.0) || !std::isfinite(force_hysteresis_n)) {
    return fail("force_hysteresis_n: expected a finite value >= 0");
  }
  if (!(touchdown_debounce_s >= 0.0) || !(liftoff_debounce_s >= 0.0)) {
    return fail("touchdown_debounce_s, liftoff_debounce_s: expected values >= 0");
  }
  if (!(impact_window_s >= 0.0)) return fail("impact_window_s: expected a value >= 0");
  return true;
}

ContactDetector::ContactDetector(int num_legs, const ContactOptions& options)
    : options_(options), raw_(num_legs), legs_(num_legs) {
  CHECK_GT(num_legs, 0);
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
}

void ContactDetector::Reset() {
  raw_.assign(raw_.size(), Raw{});
  legs_.assign(legs_.size(), LegContact{});
  started_ = false;
}

bool ContactDetector::RawDecision(bool previous, bool initialized, double value) const {
  if (options_.source == ContactOptions::Source::kProbability) {
    return value >= options_.probability_threshold;
  }
  const double hi = options_.force_threshold_n + 0.5 * options_.force_hysteresis_n;
  const double lo = options_.force_threshold_n - 0.5 * options_.force_hysteresis_n;
  // Inside the band a fresh detector has no state to keep: decide on the threshold itself.
  if (!initialized) return value >= options_.force_threshold_n;
  if (value > hi) return true;
  if (value < lo) return false;
  return previous;
}

const std::vector<LegContact>& ContactDetector::Update(Timestamp t_ns,
                                                       const Eigen::VectorXd& signal) {
  CHECK_EQ(signal.size(), NumLegs());
  if (started_ && t_ns <= last_t_ns_) {
    throw InputError("contacts", 0, "t_ns",
                     "expected strictly increasing timestamps, got " + std::to_string(t_ns) +
                         " after " + std::to_string(last_t_ns_));
  }
  const Timestamp touchdown_debounce = FromSeconds(options_.touchdown_debounce_s);
  const Timestamp liftoff_debounce = FromSeconds(options_.liftoff_debounce_s);
  const Timestamp impact_window = FromSeconds(options_.impact_window_s);
  for (int leg = 0; leg < NumLegs(); ++leg) {
    Raw& raw = raw_[leg];
    LegContact& out = legs_[leg];
    const double value = signal[leg];
    if (!raw.initialized) {
      if (!std::isfinite(value)) continue;  // no information yet: stays swing
      raw.stance = RawDecision(false, false, value);
      raw.initialized = true;
      raw.since_ns = t_ns;
      // The first sample is trusted without debounce: a standing robot starts in stance, and that
      // touchdown lies in the past (no impact).
      out.stance = raw.stance;
      out.impact = false;
      continue;
    }
    if (std::isfinite(value)) {
      const bool decision = RawDecision(raw.stance, true, value);
      if (decision != raw.stance) {
        raw.stance = decision;
        raw.since_ns = t_ns;
      }
    }
    if (raw.stance != out.stance) {
      const Timestamp needed = raw.stance ? touchdown_debounce : liftoff_debounce;
      if (t_ns - raw.since_ns >= needed) {
        out.stance = raw.stance;
        if (out.stance) {
          out.touchdown_ns = raw.since_ns;
        } else {
          out.liftoff_ns = raw.since_ns;
        }
      }
    }
    out.impact = out.stance && out.touchdown_ns != std::numeric_limits<Timestamp>::min() &&
                 t_ns - out.touchdown_ns < impact_window;
  }
  started_ = true;
  last_t_ns_ = t_ns;
  return legs_;
}

Eigen::Vector3d EstimateFootForce(const RobotModel& robot, int leg, const Eigen::VectorXd& q_leg,
                                  const Eigen::VectorXd& tau_leg, double damping) {
  CHECK_EQ(q_leg.size(), tau_leg.size());
  Eigen::Matrix<double, 3, Eigen::Dynamic> J;
  robot.FootPosition(leg, q_leg, &J);
  const Eigen::Matrix3d A = J * J.transpose() + damping * damping * Eigen::Matrix3d::Identity();
  return -A.ldlt().solve(J * tau_leg);
}

double NormalForce(const Eigen::Vector3d& f_B, const Eigen::Vector3d& up_B) {
  const double n = up_B.norm();
  CHECK_GT(n, 0.0);
  return f_B.dot(up_B) / n;
}

}  // namespace vikd
