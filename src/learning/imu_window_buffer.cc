#include "vikd/learning/imu_window_buffer.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"

namespace vikd {

bool ImuWindowOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& what) {
    if (why != nullptr) *why = what;
    return false;
  };
  if (!(std::isfinite(window_s) && window_s > 0.0)) return fail("window_s must be > 0");
  if (samples < 2) return fail("samples must be >= 2");
  if (!(std::isfinite(max_gap_s) && max_gap_s > 0.0)) return fail("max_gap_s must be > 0");
  if (!(std::isfinite(context_s) && context_s >= 0.0)) return fail("context_s must be >= 0");
  const double context_columns = context_s * samples / window_s;
  if (std::abs(context_columns - std::round(context_columns)) > 1e-6 * (1.0 + context_columns)) {
    return fail("context_s must be a multiple of window_s / samples");
  }
  if (!(std::isfinite(buffer_s) && buffer_s >= window_s + context_s)) {
    return fail("buffer_s must be finite and >= window_s + context_s");
  }
  return true;
}

int ImuWindowOptions::context_samples() const {
  return static_cast<int>(std::lround(context_s * samples / window_s));
}

ImuWindowBuffer::ImuWindowBuffer(const ImuWindowOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw InputError("ImuWindowOptions", 0, "", why);
  window_ns_ = FromSeconds(options_.window_s);
  context_ns_ = FromSeconds(options_.context_s);
}

bool ImuWindowBuffer::AddSample(const ImuSample& sample, const Eigen::Quaterniond& q_W_I) {
  if (!entries_.empty() && sample.t_ns <= entries_.back().sample.t_ns) return false;
  if (!sample.gyro.allFinite() || !sample.accel.allFinite() || !q_W_I.coeffs().allFinite()) {
    return false;
  }
  const double norm = q_W_I.coeffs().norm();
  if (!(norm > 1e-12)) return false;
  entries_.push_back({sample, Eigen::Quaterniond(q_W_I.coeffs() / norm)});
  const Timestamp keep_from = sample.t_ns - FromSeconds(options_.buffer_s);
  while (entries_.size() > 2 && entries_[1].sample.t_ns <= keep_from) entries_.pop_front();
  return true;
}

std::vector<Timestamp> ImuWindowBuffer::SampleTimesFrom(Timestamp t_from_ns) const {
  std::vector<Timestamp> t;
  for (const auto& e : entries_) {
    if (e.sample.t_ns >= t_from_ns) t.push_back(e.sample.t_ns);
  }
  return t;
}

void ImuWindowBuffer::SetOrientationsFrom(Timestamp t_from_ns,
                                          const std::vector<Eigen::Quaterniond>& q) {
  size_t k = 0;
  for (auto& e : entries_) {
    if (e.sample.t_ns < t_from_ns) continue;
    CHECK_LT(k, q.size()) << "fewer orientations than samples";
    e.q_W_I = q[k++].normalized();
  }
  CHECK_EQ(k, q.size()) << "more orientations than samples";
}

bool ImuWindowBuffer::Covers(Timestamp t_end_ns) const {
  if (entries_.empty()) return false;
  return entries_.front().sample.t_ns <= t_end_ns - window_ns_ - context_ns_ &&
         entries_.back().sample.t_ns >= t_end_ns;
}

void ImuWindowBuffer::Interpolate(Timestamp t, size_t* hint, Eigen::Vector3d* gyro,
                                  Eigen::Vector3d* accel, Eigen::Quaterniond* q) const {
  size_t i = *hint;
  while (i + 1 < entries_.size() && entries_[i + 1].sample.t_ns <= t) ++i;
  *hint = i;
  const Entry& a = entries_[i];
  if (a.sample.t_ns == t || i + 1 == entries_.size()) {
    *gyro = a.sample.gyro;
    *accel = a.sample.accel;
    *q = a.q_W_I;
    return;
  }
  const Entry& b = entries_[i + 1];
  const double alpha =
      static_cast<double>(t - a.sample.t_ns) / static_cast<double>(b.sample.t_ns - a.sample.t_ns);
  *gyro = (1.0 - alpha) * a.sample.gyro + alpha * b.sample.gyro;
  *accel = (1.0 - alpha) * a.sample.accel + alpha * b.sample.accel;
  *q = a.q_W_I.slerp(alpha, b.q_W_I);
}

bool ImuWindowBuffer::BuildWindow(Timestamp t_end_ns, const Eigen::Vector3d& b_g,
                                  const Eigen::Vector3d& b_a, ImuWindow* window,
                                  std::string* why) const {
  auto fail = [why](const std::string& what) {
    if (why != nullptr) *why = what;
    return false;
  };
  if (!b_g.allFinite() || !b_a.allFinite()) return fail("bias estimate is not finite");
  const Timestamp t_start_ns = t_end_ns - window_ns_;
  const Timestamp t_input_ns = t_start_ns - context_ns_;
  if (!Covers(t_end_ns)) {
    return fail(entries_.empty()
                    ? "no IMU samples buffered"
                    : "IMU buffer [" + std::to_string(oldest_ns()) + ", " +
                          std::to_string(newest_ns()) + "] ns does not cover [" +
                          std::to_string(t_input_ns) + ", " + std::to_string(t_end_ns) + "] ns");
  }
  // First sample at or before the input's start, and at or before t_i.
  const auto at_or_before = [this](Timestamp t0) {
    auto it = std::upper_bound(entries_.begin(), entries_.end(), t0,
                               [](Timestamp t, const Entry& e) { return t < e.sample.t_ns; });
    return static_cast<size_t>(std::distance(entries_.begin(), it)) - 1;
  };
  const size_t start = at_or_before(t_input_ns);
  const Timestamp max_gap_ns = FromSeconds(options_.max_gap_s);
  for (size_t i = start; i + 1 < entries_.size() && entries_[i].sample.t_ns < t_end_ns; ++i) {
    const Timestamp gap = entries_[i + 1].sample.t_ns - entries_[i].sample.t_ns;
    if (gap > max_gap_ns) {
      return fail("IMU gap of " + std::to_string(ToSeconds(gap)) +
                  " s at t = " + std::to_string(entries_[i].sample.t_ns) +
                  " ns exceeds max_gap_s = " + std::to_string(options_.max_gap_s));
    }
  }

  const int n = options_.samples + options_.context_samples();
  window->t_start_ns = t_start_ns;
  window->t_end_ns = t_end_ns;
  window->samples = n;
  window->context_samples = options_.context_samples();
  window->data.assign(static_cast<size_t>(6) * n, 0.0f);

  size_t hint = at_or_before(t_start_ns);
  Eigen::Vector3d gyro, accel;
  Eigen::Quaterniond q_start;
  Interpolate(t_start_ns, &hint, &gyro, &accel, &q_start);
  hint = start;
  const Eigen::Matrix3d R_start = q_start.toRotationMatrix();
  window->q_W_I_start = q_start;
  window->yaw = so3::Yaw(R_start);
  window->H = so3::Rz(window->yaw);
  const Eigen::Matrix3d Ht = window->H.transpose();

  Eigen::Quaterniond q;
  for (int k = 0; k < n; ++k) {
    // Offsets are computed in integer ns from t_j so the last sample is exactly t_j.
    const Timestamp offset = static_cast<Timestamp>(std::llround(
        static_cast<double>(n - 1 - k) * static_cast<double>(window_ns_) / options_.samples));
    Interpolate(t_end_ns - offset, &hint, &gyro, &accel, &q);
    const Eigen::Matrix3d A = Ht * q.toRotationMatrix();
    const Eigen::Vector3d w = A * (gyro - b_g);
    const Eigen::Vector3d f = A * (accel - b_a);
    for (int c = 0; c < 3; ++c) {
      window->data[static_cast<size_t>(c) * n + k] = static_cast<float>(w[c]);
      window->data[static_cast<size_t>(c + 3) * n + k] = static_cast<float>(f[c]);
    }
  }
  return true;
}

}  // namespace vikd
