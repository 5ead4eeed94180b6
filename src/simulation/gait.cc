#include "vikd/simulation/gait.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace vikd {
namespace sim {

double MinJerk(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}
double MinJerkDerivative(double x) {
  if (x <= 0.0 || x >= 1.0) return 0.0;
  return 30.0 * x * x * (1.0 - x) * (1.0 - x);
}
namespace {

// Swing height profile: 0 at both ends with zero slope and curvature, 1 at s = 0.5.
double Bump(double s) {
  s = std::clamp(s, 0.0, 1.0);
  const double q = s * (1.0 - s);
  return 64.0 * q * q * q;
}
double BumpDerivative(double s) {
  if (s <= 0.0 || s >= 1.0) return 0.0;
  const double q = s * (1.0 - s);
  return 192.0 * q * q * (1.0 - 2.0 * s);
}

// First-order autoregressive noise with correlation time tau and stationary σ, at knots dt.
std::vector<double> Ar1(int n, double dt, double tau, double sigma, Random* rng) {
  std::vector<double> x(n, 0.0);
  if (sigma <= 0.0 || n == 0) return x;
  const double a = std::exp(-dt / tau);
  const double b = std::sqrt(1.0 - a * a) * sigma;
  x[0] = rng->Normal(sigma);
  for (int k = 1; k < n; ++k) x[k] = a * x[k - 1] + b * rng->Normal();
  return x;
}

// A parameter that wanders within [lo, hi]: new targets every 4–10 s, linear in between.
std::vector<double> SlowParameter(int n, double dt, double lo, double hi, Random* rng) {
  std::vector<double> x(n, lo);
  double t_a = 0.0, v_a = rng->Uniform(lo, hi);
  double t_b = rng->Uniform(4.0, 10.0), v_b = rng->Uniform(lo, hi);
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    while (t > t_b) {
      t_a = t_b;
      v_a = v_b;
      t_b += rng->Uniform(4.0, 10.0);
      v_b = rng->Uniform(lo, hi);
    }
    x[k] = v_a + (v_b - v_a) * (t - t_a) / (t_b - t_a);
  }
  return x;
}

std::vector<double> MovingAverage(const std::vector<double>& x, int half) {
  const int n = static_cast<int>(x.size());
  std::vector<double> y(n);
  for (int k = 0; k < n; ++k) {
    double sum = 0.0;
    int count = 0;
    for (int j = std::max(0, k - half); j <= std::min(n - 1, k + half); ++j) {
      sum += x[j];
      ++count;
    }
    y[k] = sum / count;
  }
  return y;
}

// Touchdown/liftoff phases of one leg for cycles k_min.. (index k − k_min).
struct PhaseSchedule {
  int k_min = 0;
  std::vector<double> td, lo;
  bool InStance(double x, double margin) const {
    const int n = static_cast<int>(td.size());
    const int k0 = static_cast<int>(std::floor(x)) - k_min;
    for (int k = std::max(0, k0 - 2); k <= std::min(n - 1, k0 + 1); ++k) {
      if (x >= td[k] + margin && x <= lo[k] - margin) return true;
    }
    return false;
  }
};

// Phase in [from, from + 6) at the centre of the first window with every foot down.
bool FindAllStancePhase(const std::vector<PhaseSchedule>& legs, double from, double* phase) {
  constexpr double kStep = 0.002, kMargin = 0.004;
  auto all_down = [&](double x) {
    for (const PhaseSchedule& l : legs) {
      if (!l.InStance(x, kMargin)) return false;
    }
    return true;
  };
  for (double x = from; x < from + 6.0; x += kStep) {
    if (!all_down(x)) continue;
    double last = x;
    while (all_down(last + kStep) && last < x + 1.0) last += kStep;
    *phase = 0.5 * (x + last);
    return true;
  }
  return false;
}

// Ground plane under the robot at a pose: least-squares fit h ≈ a + b u + c w (u along the
// heading, w across) to the terrain on a 5×5 grid spanning 1.25× the nominal footprint. The
// grid (rather than the four feet alone) makes the body follow slopes and ramps but not tilt
// hard when one foot stands on a step. Returns the height under the base centre and slopes.
void FitGround(const TerrainMap& terrain, const Eigen::Vector3d& pose,
               const std::vector<LegInfo>& legs, double* a, double* b, double* c) {
  double half_u = 0.1, half_w = 0.1;
  for (const LegInfo& leg : legs) {
    half_u = std::max(half_u, 1.25 * std::abs(leg.nominal_B.x()));
    half_w = std::max(half_w, 1.25 * std::abs(leg.nominal_B.y()));
  }
  const double cy = std::cos(pose.z()), sy = std::sin(pose.z());
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
  for (int i = -2; i <= 2; ++i) {
    for (int j = -2; j <= 2; ++j) {
      const double u = 0.5 * i * half_u, w = 0.5 * j * half_w;
      const Eigen::Vector2d xy(pose.x() + cy * u - sy * w, pose.y() + sy * u + cy * w);
      const Eigen::Vector3d row(1.0, u, w);
      A += row * row.transpose();
      rhs += row * terrain.Height(xy);
    }
  }
  const Eigen::Vector3d x = A.ldlt().solve(rhs);
  *a = x[0];
  *b = x[1];
  *c = x[2];
}

}  // namespace

std::vector<double> GaitPhaseOffsets(GaitType gait, const std::vector<Eigen::Vector3d>& nominal) {
  const int n = static_cast<int>(nominal.size());
  std::vector<double> offsets(n, 0.0);
  int front_left = 0, front_right = 0, hind_left = 0, hind_right = 0;
  for (const Eigen::Vector3d& p : nominal) {
    if (p.x() > 0 && p.y() > 0) ++front_left;
    if (p.x() > 0 && p.y() < 0) ++front_right;
    if (p.x() < 0 && p.y() > 0) ++hind_left;
    if (p.x() < 0 && p.y() < 0) ++hind_right;
  }
  const bool quadruped =
      n == 4 && front_left == 1 && front_right == 1 && hind_left == 1 && hind_right == 1;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = nominal[i];
    if (quadruped) {
      const bool front = p.x() > 0, left = p.y() > 0;
      if (gait == GaitType::kTrot) {
        offsets[i] = front == left ? 0.0 : 0.5;
      } else {
        offsets[i] = front ? (left ? 0.0 : 0.5) : (left ? 0.75 : 0.25);
      }
    } else if (gait == GaitType::kTrot) {
      offsets[i] = (i % 2) * 0.5;
    } else {
      offsets[i] = static_cast<double>(i) / n;
    }
  }
  return offsets;
}

Eigen::Vector3d Stance::Displacement(double t, Eigen::Vector3d* velocity) const {
  Eigen::Vector3d d = Eigen::Vector3d::Zero(), v = Eigen::Vector3d::Zero();
  if (has_slip && t > slip.t_start) {
    // Speed profile v_p sin²(π τ/T): zero speed at both ends, peak v_p at T/2.
    const double T = slip.duration;
    const double tau = std::min(t - slip.t_start, T);
    const double dist =
        slip.peak_speed * (0.5 * tau - T / (4.0 * M_PI) * std::sin(2.0 * M_PI * tau / T));
    d.head<2>() += dist * slip.direction;
    if (t < slip.t_start + T) {
      const double s = std::sin(M_PI * tau / T);
      v.head<2>() += slip.peak_speed * s * s * slip.direction;
    }
  }
  if (has_sink && t > sink.t_start) {
    const double x = (t - sink.t_start) / sink.duration;
    d.z() -= sink.depth * MinJerk(x);
    v.z() -= sink.depth * MinJerkDerivative(x) / sink.duration;
    const double T = t_lo - t_td;
    if (T > 0.0 && sink.shear.squaredNorm() > 0.0) {
      const double u = std::min((t - t_td) / T, 1.0);
      d.head<2>() += sink.shear * MinJerk(u);
      if (u < 1.0) v.head<2>() += sink.shear * MinJerkDerivative(u) / T;
    }
  }
  if (velocity != nullptr) *velocity = v;
  return d;
}

namespace {

constexpr double kMaxFrequency = 3.0;  // hard cap [Hz] above the sampled step frequency range

// Per-sequence duty factor range and phase jitter of the gait.
struct DutyFactor {
  bool walk = false;
  double lo = 0.0, hi = 0.0, center = 0.0;
  double jitter = 0.0;  // [cycles]
};

// Touchdown and liftoff phases of every leg and cycle k_min..k_max: a duty factor wandering
// around its centre, plus phase jitter. *mean_duty gets the mean duty factor.
std::vector<PhaseSchedule> PhaseSchedules(const std::vector<LegInfo>& legs, int k_min, int k_max,
                                          const DutyFactor& df, Random* rng, double* mean_duty) {
  const int n_legs = static_cast<int>(legs.size());
  std::vector<double> duty(k_max - k_min + 1);
  {
    const std::vector<double> wander =
        Ar1(static_cast<int>(duty.size()), 1.0, 8.0, 0.25 * (df.hi - df.lo), rng);
    for (size_t k = 0; k < duty.size(); ++k) {
      duty[k] = std::clamp(df.center + wander[k], df.lo, df.hi);
    }
  }
  std::vector<PhaseSchedule> phase_schedule(n_legs);
  for (int i = 0; i < n_legs; ++i) {
    PhaseSchedule& s = phase_schedule[i];
    s.k_min = k_min;
    for (int k = k_min; k <= k_max; ++k) {
      const double base = k + legs[i].phase_offset;
      // No jitter in the first cycles: the initial standstill needs every foot down.
      const double j_td = k >= 1 ? rng->Uniform(-df.jitter, df.jitter) : 0.0;
      const double j_lo = k >= 1 ? rng->Uniform(-df.jitter, df.jitter) : 0.0;
      s.td.push_back(base + j_td);
      s.lo.push_back(base + duty[k - k_min] + j_lo);
    }
    // Keep a minimum swing of 0.04 cycles between liftoff and the next touchdown.
    for (size_t k = 0; k + 1 < s.td.size(); ++k) s.lo[k] = std::min(s.lo[k], s.td[k + 1] - 0.04);
  }
  double duty_sum = 0.0;
  for (double d : duty) duty_sum += d;
  *mean_duty = duty_sum / duty.size();
  return phase_schedule;
}

// Horizontal speed of the fastest-moving hip per knot, from the planned twist.
std::vector<double> HipSpeeds(const MotionPlan& plan, const std::vector<LegInfo>& legs) {
  const int n = plan.size();
  double hip_radius = 0.0;
  for (const LegInfo& leg : legs) hip_radius = std::max(hip_radius, leg.nominal_B.head<2>().norm());
  std::vector<double> hip_speed(n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d& tw = plan.twist[k];
    // Sideways strides are shorter than forward ones (hip abduction range): weight vy.
    hip_speed[k] = std::hypot(tw.x(), 1.4 * tw.y()) + std::abs(tw.z()) * hip_radius;
  }
  return hip_speed;
}

// Step frequency per knot: rises with the hip speed, plus a slow random wander.
// f = f0 + gain·s + wander (clamped to the frequency range), low-passed with the cadence
// adaptation time constant; f0 is a per-sequence cadence at zero speed. Where the hips would
// still travel more than max_stance_stride_m during one stance, f is raised further.
std::vector<double> StepFrequencies(const GaitOptions& g, const MotionPlan& plan,
                                    const std::vector<double>& hip_speed, const DutyFactor& df,
                                    Random* rng) {
  const int n = plan.size();
  const double dt = plan.dt;
  std::vector<double> freq(n);
  // signature_variation keeps f0 around the middle of its range and scales the wander.
  const double variation = g.signature_variation;
  const double spread = g.step_frequency_base_spread_hz;
  const double f0 = std::min(g.min_step_frequency_hz + 0.5 * (1.0 - variation) * spread +
                                 rng->Uniform(0.0, variation * spread),
                             g.max_step_frequency_hz);
  const double wander_hz = variation * g.step_frequency_wander_hz;
  auto target_at = [&](int k, double wander) {
    return std::clamp(f0 + g.step_frequency_speed_gain * hip_speed[k] + wander,
                      g.min_step_frequency_hz, g.max_step_frequency_hz);
  };
  double wander = rng->Uniform(-wander_hz, wander_hz);
  double next_change = -std::log(1.0 - rng->Uniform()) * g.frequency_change_s;
  double f = target_at(0, wander);
  const double a = std::exp(-dt / g.frequency_time_constant_s);
  std::vector<double> needed(n);
  for (int k = 0; k < n; ++k) {
    needed[k] = hip_speed[k] * std::min(df.hi, df.center + 0.03) / g.max_stance_stride_m;
  }
  const int half = static_cast<int>(std::round(1.0 / dt));
  for (int k = 0; k < n; ++k) {
    const double t = plan.KnotTime(k);
    if (t > next_change) {
      wander = rng->Uniform(-wander_hz, wander_hz);
      next_change = t - std::log(1.0 - rng->Uniform()) * g.frequency_change_s;
    }
    f = a * f + (1.0 - a) * target_at(k, wander);
    double need = 0.0;
    for (int j = std::max(0, k - half); j <= std::min(n - 1, k + half); ++j) {
      need = std::max(need, needed[j]);
    }
    freq[k] = std::min(std::max(f, need), kMaxFrequency);
  }
  return freq;
}

// Gait phase control point c and gait activity act (1 stepping, 0 standing) per knot.
struct PhaseCurve {
  std::vector<double> c, act;
};

// Standstill w from knot *k: the activity ramps down while the phase lands on an all-stance
// phase, holds (phase frozen) through the window and ramps up again; advances *k past it.
// Returns false, changing nothing, when no all-stance phase is within reach.
bool ExecuteStand(const MotionPlan& plan, const StandWindow& w, double ramp,
                  const std::vector<double>& freq, const std::vector<PhaseSchedule>& schedules,
                  int* k_io, PhaseCurve* curve, std::vector<StandWindow>* stands) {
  const int n = plan.size();
  const double dt = plan.dt;
  std::vector<double>& c = curve->c;
  std::vector<double>& act = curve->act;
  int& k = *k_io;
  const bool initial = w.t_start <= plan.t0;
  const double ramp_start = w.t_start - ramp;
  // Ramp-down knots [k, kb): the activity falls 1 → 0 and the phase lands on all-stance.
  int kb = k;
  while (kb < n - 1 && plan.KnotTime(kb) < w.t_start) ++kb;
  std::vector<double> inc(kb - k), act_mid(kb - k);
  double sum = 0.0;
  for (int j = k; j < kb; ++j) {
    const double tm = plan.KnotTime(j) + 0.5 * dt;
    act_mid[j - k] = 1.0 - MinJerk((tm - ramp_start) / ramp);
    inc[j - k] = freq[j] * dt * act_mid[j - k];
    sum += inc[j - k];
  }
  double target = c[k];
  if (!initial) {
    if (sum <= 0.0 || !FindAllStancePhase(schedules, c[k] + 0.5 * sum, &target)) {
      return false;  // no standstill possible here: keep stepping in place
    }
  }
  const double scale = sum > 0.0 ? (target - c[k]) / sum : 0.0;
  for (int j = k; j < kb; ++j) {
    c[j + 1] = c[j] + scale * inc[j - k];
    act[j] = 1.0 - MinJerk((plan.KnotTime(j) - ramp_start) / ramp);
  }
  c[kb] = target;
  k = kb;
  while (k < n - 1 && plan.KnotTime(k) <= w.t_end) {
    c[k + 1] = c[k];
    act[k] = 0.0;
    ++k;
  }
  if (plan.KnotTime(k) <= w.t_end) act[k] = 0.0;
  stands->push_back({initial ? plan.t0 : w.t_start, w.t_end});
  // Ramp-up: the activity rises 0 → 1.
  while (k < n - 1 && plan.KnotTime(k) < w.t_end + ramp) {
    const double tm = plan.KnotTime(k) + 0.5 * dt;
    c[k + 1] = c[k] + freq[k] * dt * MinJerk((tm - w.t_end) / ramp);
    act[k] = MinJerk((plan.KnotTime(k) - w.t_end) / ramp);
    ++k;
  }
  return true;
}

// Gait phase control points with standstills (all feet down, phase frozen); the executed
// standstills go to *stands.
PhaseCurve GaitPhase(const MotionPlan& plan, double ramp, const std::vector<double>& freq,
                     const std::vector<PhaseSchedule>& schedules,
                     std::vector<StandWindow>* stands) {
  const int n = plan.size();
  const double dt = plan.dt;
  PhaseCurve curve;
  curve.c.assign(n, 0.0);
  curve.act.assign(n, 1.0);
  std::vector<double>& c = curve.c;
  std::vector<double>& act = curve.act;
  size_t next_stand = 0;
  int k = 0;
  if (!plan.stands.empty() && plan.stands[0].t_start <= plan.t0) {
    double start = 0.0;
    CHECK(FindAllStancePhase(schedules, 0.0, &start)) << "no initial all-stance phase";
    c[0] = start;
  }
  while (k < n - 1) {
    bool handled = false;
    while (next_stand < plan.stands.size() && !handled) {
      const StandWindow& w = plan.stands[next_stand];
      const bool initial = w.t_start <= plan.t0;
      const double ramp_start = w.t_start - ramp;
      if (!initial && plan.KnotTime(k) < ramp_start) break;
      ++next_stand;
      handled = ExecuteStand(plan, w, ramp, freq, schedules, &k, &curve, stands);
    }
    if (handled) continue;
    c[k + 1] = c[k] + freq[k] * dt;
    act[k] = 1.0;
    ++k;
  }
  if (!stands->empty() && stands->back().t_end >= plan.KnotTime(n - 1)) act[n - 1] = 0.0;
  return curve;
}

// Ground under the base per knot: the height of the fitted ground plane, lowered where a foot
// steps down, and the plane's slopes along and across the heading.
struct GroundProfile {
  std::vector<double> height, slope_u, slope_w;
};

// Reach limit: no hip may stand more than kReachMargin above the lowest ground near its foot
// (±0.15 m along the heading: the stride) than in the nominal posture, so the body crouches
// when a foot steps down a stair; on an aligned ramp the limit is inactive.
void LimitToReach(const GaitOptions& g, const TerrainMap& terrain, const MotionPlan& plan,
                  const std::vector<LegInfo>& legs, GroundProfile* profile) {
  constexpr double kReachMargin = 0.04;
  const int n = plan.size();
  std::vector<double>& ground = profile->height;
  const std::vector<double>& slope_u = profile->slope_u;
  const std::vector<double>& slope_w = profile->slope_w;
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d& pose = plan.pose[j];
    const double cy = std::cos(pose.z()), sy = std::sin(pose.z());
    const double pitch = -std::atan(slope_u[j]) * g.terrain_pitch_alignment;
    const double roll = std::atan(slope_w[j]) * g.terrain_pitch_alignment;
    for (const LegInfo& leg : legs) {
      double lowest = std::numeric_limits<double>::infinity();
      for (double du : {-0.15, 0.0, 0.15}) {
        const double u = leg.nominal_B.x() + du, w = leg.nominal_B.y();
        lowest = std::min(lowest, terrain.Height(Eigen::Vector2d(pose.x() + cy * u - sy * w,
                                                                 pose.y() + sy * u + cy * w)));
      }
      // Hip height above the base centre for this tilt: −u sin(pitch) + w sin(roll).
      const double hip = -leg.nominal_B.x() * std::sin(pitch) + leg.nominal_B.y() * std::sin(roll);
      ground[j] = std::min(ground[j], lowest + kReachMargin - hip);
    }
  }
}

// Fits the ground under every knot, smooths the slopes and applies the reach limit; the height
// is eroded then smoothed, so the crouch starts before the step down.
GroundProfile GroundUnderBase(const GaitOptions& g, const TerrainMap& terrain,
                              const MotionPlan& plan, const std::vector<LegInfo>& legs) {
  const int n = plan.size();
  const double dt = plan.dt;
  GroundProfile profile;
  std::vector<double>& ground = profile.height;
  ground.resize(n);
  profile.slope_u.resize(n);
  profile.slope_w.resize(n);
  for (int j = 0; j < n; ++j) {
    FitGround(terrain, plan.pose[j], legs, &ground[j], &profile.slope_u[j], &profile.slope_w[j]);
  }
  const int smooth = std::max(1, static_cast<int>(std::round(0.2 / dt)));
  profile.slope_u = MovingAverage(profile.slope_u, smooth);
  profile.slope_w = MovingAverage(profile.slope_w, smooth);
  LimitToReach(g, terrain, plan, legs, &profile);
  std::vector<double> eroded(n);
  for (int j = 0; j < n; ++j) {
    double m = ground[j];
    for (int q = std::max(0, j - smooth); q <= std::min(n - 1, j + smooth); ++q) {
      m = std::min(m, ground[q]);
    }
    eroded[j] = m;
  }
  ground = MovingAverage(eroded, smooth);
  return profile;
}

// Control points of the base pose channels (x, y, z, yaw, roll, pitch) per knot.
struct PoseControlPoints {
  std::vector<double> x, y, z, yaw, roll, pitch;
};

// The planned pose at the standing height over the ground profile, tilted with the terrain,
// plus slow random body perturbations and height variation while stepping (scaled by act).
PoseControlPoints BasePose(const GaitOptions& g, const MotionPlan& plan,
                           const GroundProfile& profile, const std::vector<double>& act,
                           double base_height_m, Random* rng) {
  const int n = plan.size();
  const double dt = plan.dt;
  const std::vector<double> pert_x = Ar1(n, dt, 0.25, g.body_perturbation_m, rng);
  const std::vector<double> pert_y = Ar1(n, dt, 0.25, g.body_perturbation_m, rng);
  const std::vector<double> pert_z = Ar1(n, dt, 0.25, g.body_perturbation_m, rng);
  const std::vector<double> pert_yaw = Ar1(n, dt, 0.25, g.body_perturbation_rad, rng);
  const std::vector<double> pert_roll = Ar1(n, dt, 0.25, g.body_perturbation_rad, rng);
  const std::vector<double> pert_pitch = Ar1(n, dt, 0.25, g.body_perturbation_rad, rng);
  const std::vector<double> height_var = Ar1(n, dt, 3.0, g.body_height_variation_m, rng);
  PoseControlPoints cp;
  for (std::vector<double>* v : {&cp.x, &cp.y, &cp.z, &cp.yaw, &cp.roll, &cp.pitch}) v->resize(n);
  for (int j = 0; j < n; ++j) {
    const double a = act[j];
    cp.x[j] = plan.pose[j].x() + a * pert_x[j];
    cp.y[j] = plan.pose[j].y() + a * pert_y[j];
    cp.z[j] = profile.height[j] + base_height_m + a * (height_var[j] + pert_z[j]);
    cp.yaw[j] = plan.pose[j].z() + a * pert_yaw[j];
    const double tilt_pitch = std::clamp(-std::atan(profile.slope_u[j]), -0.35, 0.35);
    const double tilt_roll = std::clamp(std::atan(profile.slope_w[j]), -0.35, 0.35);
    cp.pitch[j] = tilt_pitch * g.terrain_pitch_alignment + a * pert_pitch[j];
    cp.roll[j] = tilt_roll * g.terrain_pitch_alignment + a * pert_roll[j];
  }
  return cp;
}

// Quintic B-spline through per-knot control points (control point k sits at knot time k).
QuinticBSpline KnotSpline(const MotionPlan& plan, std::vector<double> v) {
  const double tb = plan.t0 + 2.0 * plan.dt;
  return QuinticBSpline(tb, plan.dt, std::move(v));
}

// Oscillations at harmonics of the gait phase with slowly wandering amplitudes that grow
// with the hip speed: r0 + (1 − r0)·min(s / s_ref, cap) (s_ref = reference speed).
std::vector<BaseTrajectory::Oscillation> GaitOscillations(
    const GaitOptions& g, const MotionPlan& plan, const DutyFactor& df,
    const std::vector<double>& hip_speed, const std::vector<double>& freq,
    const std::vector<double>& act, Random* rng) {
  const int n = plan.size();
  const double dt = plan.dt;
  std::vector<double> speed_factor(n);
  for (int j = 0; j < n; ++j) {
    speed_factor[j] =
        g.oscillation_rest_fraction + (1.0 - g.oscillation_rest_fraction) *
                                          std::min(hip_speed[j] / g.oscillation_reference_speed_mps,
                                                   g.oscillation_max_speed_factor);
  }
  std::vector<BaseTrajectory::Oscillation> osc;
  auto push = [&](BaseTrajectory::Channel ch, double harmonic, double phase0,
                  std::vector<double> amp) {
    BaseTrajectory::Oscillation x;
    x.channel = ch;
    x.harmonic = harmonic;
    x.phase0 = phase0;
    x.amplitude = KnotSpline(plan, std::move(amp));
    osc.push_back(std::move(x));
  };
  auto add_locked = [&](BaseTrajectory::Channel ch, double harmonic, double lo, double hi,
                        double phase0) {
    if (hi <= 0.0) return;
    std::vector<double> amp = SlowParameter(n, dt, lo, hi, rng);
    for (int j = 0; j < n; ++j) amp[j] *= act[j] * speed_factor[j];
    push(ch, harmonic, phase0, std::move(amp));
  };
  auto add = [&](BaseTrajectory::Channel ch, double harmonic, double lo, double hi) {
    if (hi <= 0.0) return;
    std::vector<double> amp = SlowParameter(n, dt, lo, hi, rng);
    for (int j = 0; j < n; ++j) amp[j] *= act[j] * speed_factor[j];
    push(ch, harmonic, rng->Uniform(0.0, 2.0 * M_PI), std::move(amp));
  };
  // Vertical bob, phase-locked to the stances: lowest at mid-stance of the legs with phase
  // offset 0 (φ = D/2), i.e. A·cos(4π(φ − D/2) + π), with a small per-sequence phase error.
  const double lock_error = g.signature_variation * rng->Normal(0.3);
  const double bob_phase0 = M_PI - 2.0 * M_PI * df.center + lock_error;
  add_locked(BaseTrajectory::kZ, 2.0, g.min_bob_m, g.max_bob_m, bob_phase0);
  add(BaseTrajectory::kRoll, 1.0, g.min_roll_sway_rad, g.max_roll_sway_rad);
  add(BaseTrajectory::kPitch, 2.0, g.min_pitch_sway_rad, g.max_pitch_sway_rad);
  add(BaseTrajectory::kPitch, 1.0, 0.0, 0.4 * g.max_pitch_sway_rad);
  add(BaseTrajectory::kYaw, 1.0, 0.0, g.max_yaw_sway_rad);
  const double surge_harmonic = df.walk ? 4.0 : 2.0;
  add(BaseTrajectory::kSurge, surge_harmonic, 0.0, g.signature_variation * g.max_surge_m);
  add(BaseTrajectory::kLateral, 1.0, 0.0, g.max_surge_m);
  // Braking and propulsion along the velocity (heading frame): the body decelerates in the
  // first half of each stance and accelerates in the second, so the fore-aft acceleration is
  // ω·Δv·sin(θ) with θ = h·2π(φ − D/2) (0 at mid-stance) and Δv = ratio·v; as a position
  // oscillation (Δv/ω)·cos(θ + π/2), phase-locked to the bob. Signed amplitudes (vx, vy).
  if (g.max_stride_surge_ratio > 0.0) {
    const std::vector<double> ratio =
        SlowParameter(n, dt, g.min_stride_surge_ratio, g.max_stride_surge_ratio, rng);
    const double phase0 = M_PI / 2.0 - surge_harmonic * M_PI * df.center + lock_error;
    std::vector<double> ax(n), ay(n);
    for (int j = 0; j < n; ++j) {
      const double omega = 2.0 * M_PI * surge_harmonic * std::max(freq[j], 0.1);
      ax[j] = act[j] * ratio[j] * plan.twist[j].x() / omega;
      ay[j] = act[j] * ratio[j] * plan.twist[j].y() / omega;
    }
    push(BaseTrajectory::kSurge, surge_harmonic, phase0, std::move(ax));
    push(BaseTrajectory::kLateral, surge_harmonic, phase0, std::move(ay));
  }
  return osc;
}

// Random terrain perturbation of a stance on `patch`: a slip on slippery ground (with the
// scenario's slip probability), a sink on soft ground.
void PerturbStance(const ScenarioOptions& o, const SurfacePatch& patch, const BaseTrajectory& base,
                   Random* rng, Stance* stance) {
  const TerrainOptions& to = o.terrain;
  const double slip_probability =
      o.scenario == Scenario::kMine ? to.mine_slip_probability : to.slip_probability;
  Stance& s = *stance;
  const double t_stance = s.t_lo - s.t_td;
  if (patch.type == TerrainType::kSlippery && rng->Bernoulli(slip_probability)) {
    const double t_s = s.t_td + rng->Uniform(0.0, 0.4) * t_stance;
    const double T =
        std::min(rng->Uniform(to.min_slip_duration_s, to.max_slip_duration_s), s.t_lo - t_s - 0.01);
    if (T >= to.min_slip_duration_s) {
      s.has_slip = true;
      s.slip.t_start = t_s;
      s.slip.duration = T;
      s.slip.peak_speed = rng->Uniform(to.min_slip_speed_mps, to.max_slip_speed_mps);
      const Eigen::Vector3d v = base.Evaluate(t_s).v_W_B;
      double angle = rng->Uniform(-M_PI, M_PI);
      if (v.head<2>().norm() > 0.1) angle = std::atan2(-v.y(), -v.x()) + rng->Normal(0.7);
      s.slip.direction = Eigen::Vector2d(std::cos(angle), std::sin(angle));
    }
  } else if (patch.type == TerrainType::kSoft) {
    const double T =
        std::min(rng->Uniform(to.min_sink_duration_s, to.max_sink_duration_s), 0.8 * t_stance);
    if (T > 0.02) {
      s.has_sink = true;
      s.sink.t_start = s.t_td;
      s.sink.duration = T;
      s.sink.depth = rng->Uniform(to.min_sink_m, to.max_sink_m);
      const Eigen::Vector3d v = base.Evaluate(s.t_td).v_W_B;
      if (to.soft_shear_ratio > 0.0 && v.head<2>().norm() > 0.05) {
        s.sink.shear = -to.soft_shear_ratio * s.sink.depth * v.head<2>().normalized();
      }
    }
  }
}

// Stances of one leg within the base trajectory: times from the phase schedule, footholds
// (Raibert-like) and, inside the sequence, slips and sinks.
std::vector<Stance> LegStances(const ScenarioOptions& o, const PhaseSchedule& ps,
                               const LegInfo& leg, const BaseTrajectory& base,
                               const TerrainMap& terrain, Random* rng) {
  const GaitOptions& g = o.gait;
  const double t_begin = base.t_begin(), t_end = base.t_end();
  std::vector<Stance> stances;
  for (size_t kc = 0; kc < ps.td.size(); ++kc) {
    Stance s;
    s.phase_td = ps.td[kc];
    s.phase_lo = ps.lo[kc];
    s.t_td = base.TimeOfPhase(s.phase_td);
    s.t_lo = base.TimeOfPhase(s.phase_lo);
    if (s.t_lo <= t_begin) continue;  // entirely before the start
    if (s.t_td >= t_end) break;
    const bool first = stances.empty();
    // Foothold: the hip position at mid-stance projected on the ground, i.e.
    // p_hip(t_td) + v·T_stance/2 for a steady walk, using the actual future trajectory.
    const double t_mid = first ? t_begin : 0.5 * (s.t_td + s.t_lo);
    const BaseState st = base.Evaluate(t_mid);
    const double cyaw_mid = std::cos(st.yaw), syaw_mid = std::sin(st.yaw);
    const Eigen::Vector2d nom = leg.nominal_B.head<2>();
    Eigen::Vector2d xy =
        st.p_W_B.head<2>() + Eigen::Vector2d(cyaw_mid * nom.x() - syaw_mid * nom.y(),
                                             syaw_mid * nom.x() + cyaw_mid * nom.y());
    if (!first)
      xy += Eigen::Vector2d(rng->Normal(g.foothold_noise_m), rng->Normal(g.foothold_noise_m));
    s.foothold_W = Eigen::Vector3d(xy.x(), xy.y(), terrain.Height(xy));
    // Perturbations only for stances inside the sequence.
    const SurfacePatch* patch = terrain.PatchAt(xy);
    if (!first && patch != nullptr && s.t_td >= 0.0 && s.t_lo <= o.duration_s) {
      PerturbStance(o, *patch, base, rng, &s);
    }
    stances.push_back(s);
  }
  return stances;
}

// Swing apex of the swing after each stance: above the higher end and the ground between, by a
// random step height (summed into *step_sum, counted in *step_count).
void SetSwingApexes(const GaitOptions& g, const TerrainMap& terrain, double step_center,
                    double step_sigma, Random* rng, std::vector<Stance>* stances, double* step_sum,
                    int* step_count) {
  for (size_t kc = 0; kc + 1 < stances->size(); ++kc) {
    Stance& a = (*stances)[kc];
    const Stance& b = (*stances)[kc + 1];
    const Eigen::Vector3d p0 = a.foothold_W + a.Displacement(a.t_lo, nullptr);
    const Eigen::Vector3d p1 = b.foothold_W;
    double top = std::max(p0.z(), p1.z());
    for (int q = 1; q < 8; ++q) {
      const Eigen::Vector2d xy = p0.head<2>() + (q / 8.0) * (p1 - p0).head<2>();
      top = std::max(top, terrain.Height(xy));
    }
    const double h =
        std::clamp(step_center + rng->Normal(step_sigma), g.min_step_height_m, g.max_step_height_m);
    *step_sum += h;
    ++*step_count;
    a.swing_apex = top + h - 0.5 * (p0.z() + p1.z());
  }
}

// The options with the random variation of the bob and braking amplitudes scaled by
// g.signature_variation (k): their ranges shrink to the midpoints. The cadence, lock error and
// random surge apply k where they are drawn. The random draws stay the same in number and
// order, so k = 1 is the unscaled simulation.
GaitOptions ScaleSignatureVariation(GaitOptions g) {
  const double k = g.signature_variation;
  if (k == 1.0) return g;  // bit-identical to the unscaled ranges
  auto shrink = [k](double* lo, double* hi) {
    const double mid = 0.5 * (*lo + *hi), half = 0.5 * (*hi - *lo);
    *lo = mid - k * half;
    *hi = mid + k * half;
  };
  shrink(&g.min_bob_m, &g.max_bob_m);
  shrink(&g.min_stride_surge_ratio, &g.max_stride_surge_ratio);
  return g;
}

}  // namespace

GaitPlan BuildGait(const ScenarioOptions& o, const MotionPlan& plan, const Scene& scene,
                   const std::vector<LegInfo>& legs, double base_height_m, Random* rng) {
  const GaitOptions g = ScaleSignatureVariation(o.gait);
  const int n = plan.size();
  const double dt = plan.dt;
  const int n_legs = static_cast<int>(legs.size());
  CHECK_GT(n, 12);
  CHECK_GT(n_legs, 0);
  GaitPlan out;
  out.legs = legs;
  out.base_height_m = base_height_m;
  DutyFactor df;
  df.walk = g.type == GaitType::kWalk;
  df.lo = df.walk ? g.walk_min_duty : g.trot_min_duty;
  df.hi = df.walk ? g.walk_max_duty : g.trot_max_duty;
  df.center = rng->Uniform(df.lo, df.hi);
  df.jitter = df.walk ? 0.5 * g.phase_jitter_cycles : g.phase_jitter_cycles;

  // ---- Phase-space schedule: touchdown and liftoff phases of every leg and cycle. ----
  const int k_min = -3;
  const int k_max = static_cast<int>(std::ceil((n * dt + 2.0) * kMaxFrequency)) + 8;
  const std::vector<PhaseSchedule> phase_schedule =
      PhaseSchedules(legs, k_min, k_max, df, rng, &out.mean_duty);

  // ---- Step frequency per knot, then the gait phase with standstills. ----
  const std::vector<double> hip_speed = HipSpeeds(plan, legs);
  const std::vector<double> freq = StepFrequencies(g, plan, hip_speed, df, rng);
  const PhaseCurve phase = GaitPhase(plan, o.motion.gait_ramp_s, freq, phase_schedule, &out.stands);

  // ---- Base channels. ----
  const GroundProfile ground = GroundUnderBase(g, scene.terrain, plan, legs);
  const PoseControlPoints pose = BasePose(g, plan, ground, phase.act, base_height_m, rng);
  std::vector<BaseTrajectory::Oscillation> osc =
      GaitOscillations(g, plan, df, hip_speed, freq, phase.act, rng);
  out.base =
      BaseTrajectory(KnotSpline(plan, pose.x), KnotSpline(plan, pose.y), KnotSpline(plan, pose.z),
                     KnotSpline(plan, pose.yaw), KnotSpline(plan, pose.roll),
                     KnotSpline(plan, pose.pitch), KnotSpline(plan, phase.c), std::move(osc));

  // ---- Stances: times, footholds (Raibert-like), slips and sinks. ----
  const double step_center = rng->Uniform(g.min_step_height_m, g.max_step_height_m);
  const double step_sigma = 0.15 * (g.max_step_height_m - g.min_step_height_m);
  double step_sum = 0.0;
  int step_count = 0;
  out.schedules.resize(n_legs);
  for (int i = 0; i < n_legs; ++i) {
    std::vector<Stance>& stances = out.schedules[i].stances;
    stances = LegStances(o, phase_schedule[i], legs[i], out.base, scene.terrain, rng);
    SetSwingApexes(g, scene.terrain, step_center, step_sigma, rng, &stances, &step_sum,
                   &step_count);
  }
  out.mean_step_height_m = step_count > 0 ? step_sum / step_count : step_center;
  return out;
}

Eigen::Vector3d FootState(const LegSchedule& schedule, const BaseTrajectory& base, double t,
                          Eigen::Vector3d* v_W, int* cursor, bool* in_stance) {
  const std::vector<Stance>& st = schedule.stances;
  CHECK(!st.empty());
  int& c = *cursor;
  c = std::clamp(c, 0, static_cast<int>(st.size()) - 1);
  while (c > 0 && st[c].t_td > t) --c;
  while (c + 1 < static_cast<int>(st.size()) && st[c + 1].t_td <= t) ++c;
  const Stance& s = st[c];
  if (t <= s.t_lo || c + 1 == static_cast<int>(st.size())) {
    Eigen::Vector3d v;
    const Eigen::Vector3d p = s.foothold_W + s.Displacement(t, &v);
    if (v_W != nullptr) *v_W = v;
    if (in_stance != nullptr) *in_stance = true;
    return p;
  }
  const Stance& next = st[c + 1];
  const Jet2 phase = base.Phase(t);
  const double span = next.phase_td - s.phase_lo;
  const double x = std::clamp((phase.v - s.phase_lo) / span, 0.0, 1.0);
  const double dx = phase.d1 / span;
  const Eigen::Vector3d p0 = s.foothold_W + s.Displacement(s.t_lo, nullptr);
  const Eigen::Vector3d d = next.foothold_W - p0;
  const double b = MinJerk(x), db = MinJerkDerivative(x) * dx;
  Eigen::Vector3d p = p0 + b * d;
  p.z() += s.swing_apex * Bump(x);
  if (v_W != nullptr) {
    *v_W = db * d;
    v_W->z() += s.swing_apex * BumpDerivative(x) * dx;
  }
  if (in_stance != nullptr) *in_stance = false;
  return p;
}

}  // namespace sim
}  // namespace vikd
