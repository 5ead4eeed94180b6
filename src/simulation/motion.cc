#include "vikd/simulation/motion.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace vikd {
namespace sim {
namespace {

double WrapAngle(double a) { return std::atan2(std::sin(a), std::cos(a)); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Mine route

double MineRoute::Length() const {
  if (segments.empty()) return 0.0;
  return start_s.back() + (segments.back().b - segments.back().a).norm();
}

Eigen::Vector2d MineRoute::PointAt(double s, int* segment) const {
  CHECK(!segments.empty());
  s = std::clamp(s, 0.0, Length());
  int i =
      static_cast<int>(std::upper_bound(start_s.begin(), start_s.end(), s) - start_s.begin()) - 1;
  i = std::clamp(i, 0, static_cast<int>(segments.size()) - 1);
  if (segment != nullptr) *segment = i;
  const Segment& g = segments[i];
  const double len = (g.b - g.a).norm();
  const double f = len > 0.0 ? (s - start_s[i]) / len : 0.0;
  return g.a + std::clamp(f, 0.0, 1.0) * (g.b - g.a);
}

double MineRoute::Project(const Eigen::Vector2d& p, int* segment, int hint) const {
  CHECK(!segments.empty());
  const int n = static_cast<int>(segments.size());
  int lo = 0, hi = n;
  if (hint >= 0) {
    lo = std::max(0, hint - 2);
    hi = std::min(n, hint + 4);
  }
  double best_d = std::numeric_limits<double>::infinity(), best_s = 0.0;
  int best_i = lo;
  for (int i = lo; i < hi; ++i) {
    const Segment& g = segments[i];
    const Eigen::Vector2d ab = g.b - g.a;
    const double len2 = ab.squaredNorm();
    const double f = len2 > 0.0 ? std::clamp((p - g.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (g.a + f * ab - p).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best_i = i;
      best_s = start_s[i] + f * std::sqrt(len2);
    }
  }
  if (segment != nullptr) *segment = best_i;
  return best_s;
}

MineRoute GenerateMineRoute(const TerrainOptions& o, double length_m, Random* rng) {
  MineRoute route;
  Eigen::Vector2d a(-3.0, 0.0);
  double heading = 0.0, total = 0.0;
  bool previous_room = false;
  const double max_heading = 100.0 * M_PI / 180.0;
  while (total < length_m) {
    MineRoute::Segment g;
    const bool first = route.segments.empty();
    g.room = !first && !previous_room && rng->Bernoulli(o.mine_room_probability);
    const double len = g.room ? rng->Uniform(10.0, 25.0)
                              : rng->Uniform(std::max(first ? 15.0 : 0.0, o.mine_min_segment_m),
                                             std::max(first ? 15.0 : 0.0, o.mine_max_segment_m));
    g.width = g.room ? rng->Uniform(o.mine_min_room_width_m, o.mine_max_room_width_m)
                     : rng->Uniform(o.mine_min_passage_width_m, o.mine_max_passage_width_m);
    g.height = g.room ? rng->Uniform(4.0, 6.0) : rng->Uniform(3.0, 4.5);
    g.a = a;
    g.b = a + len * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    route.start_s.push_back(total);
    route.segments.push_back(g);
    total += len;
    a = g.b;
    previous_room = g.room;
    double turn = rng->Sign() * rng->Uniform(20.0, 90.0) * M_PI / 180.0;
    if (std::abs(heading + turn) > max_heading) turn = -turn;
    heading += turn;
  }
  return route;
}

// ---------------------------------------------------------------------------------------------
// Command plan

const char* SegmentName(SegmentType type) {
  switch (type) {
    case SegmentType::kForward:
      return "forward";
    case SegmentType::kTurn:
      return "turn";
    case SegmentType::kSideways:
      return "sideways";
    case SegmentType::kBackward:
      return "backward";
    case SegmentType::kDiagonal:
      return "diagonal";
    case SegmentType::kStop:
      return "stop";
    case SegmentType::kReturn:
      return "return";
  }
  return "stop";
}

namespace {

class CommandGenerator {
 public:
  CommandGenerator(const ScenarioOptions& o, Random* rng)
      : m_(o.motion), rng_(rng), mine_(o.scenario == Scenario::kMine) {
    // A walking gait is slow: cap its speed (documented in docs/simulator.md).
    speed_cap_ =
        o.gait.type == GaitType::kWalk ? std::min(m_.max_speed_mps, 0.6) : m_.max_speed_mps;
  }

  double speed_cap() const { return speed_cap_; }

  CommandSegment Draw(double t, double speed_now, SegmentType previous) {
    double w[6] = {m_.weight_forward,  m_.weight_turn,     m_.weight_sideways,
                   m_.weight_backward, m_.weight_diagonal, m_.weight_stop};
    if (previous == SegmentType::kStop) w[5] = 0.0;  // never two stops in a row
    if (mine_) w[0] *= 3.0;                          // the mine is mostly walking down passages
    double total = 0.0;
    for (double x : w) total += x;
    if (total <= 0.0) {
      w[0] = 1.0;
      total = 1.0;
    }
    double r = rng_->Uniform(0.0, total);
    int type = 0;
    while (type < 5 && r >= w[type]) r -= w[type++];
    CommandSegment s;
    s.t_start = t;
    double duration = rng_->Uniform(m_.min_segment_s, m_.max_segment_s);
    const double lo = std::min(m_.min_speed_mps, speed_cap_);
    Eigen::Vector3d& c = s.command;
    switch (type) {
      case 0:
        s.type = SegmentType::kForward;
        c = Eigen::Vector3d(rng_->Uniform(lo, speed_cap_), rng_->Uniform(-0.08, 0.08),
                            rng_->Uniform(-0.3, 0.3));
        break;
      case 1:
        s.type = SegmentType::kTurn;
        c = Eigen::Vector3d(rng_->Uniform(0.0, std::min(0.4, speed_cap_)), 0.0,
                            rng_->Sign() * rng_->Uniform(0.3, m_.max_yaw_rate_radps));
        duration = std::min(duration, rng_->Uniform(1.5, 5.0));
        break;
      case 2:
        s.type = SegmentType::kSideways;
        c = Eigen::Vector3d(rng_->Uniform(-0.08, 0.08),
                            rng_->Sign() * rng_->Uniform(std::min(lo, m_.max_lateral_speed_mps),
                                                         m_.max_lateral_speed_mps),
                            rng_->Uniform(-0.15, 0.15));
        duration = std::min(duration, rng_->Uniform(2.0, 5.0));
        break;
      case 3:
        s.type = SegmentType::kBackward;
        c = Eigen::Vector3d(
            -rng_->Uniform(std::min(lo, m_.max_backward_speed_mps), m_.max_backward_speed_mps),
            rng_->Uniform(-0.08, 0.08), rng_->Uniform(-0.2, 0.2));
        duration = std::min(duration, rng_->Uniform(2.0, 4.0));
        break;
      case 4: {
        s.type = SegmentType::kDiagonal;
        const double angle = rng_->Sign() * rng_->Uniform(0.4, 1.2);
        const double speed = rng_->Uniform(lo, std::min(0.7, speed_cap_));
        c = Eigen::Vector3d(speed * std::cos(angle),
                            std::clamp(speed * std::sin(angle), -m_.max_lateral_speed_mps,
                                       m_.max_lateral_speed_mps),
                            rng_->Uniform(-0.2, 0.2));
        break;
      }
      default: {
        s.type = SegmentType::kStop;
        c.setZero();
        s.stand = rng_->Bernoulli(m_.stand_probability);
        const double decel = speed_now / m_.linear_acceleration_mps2 + 0.3;
        duration = s.stand ? decel + 2.0 * m_.gait_ramp_s + rng_->Uniform(1.0, 3.0)
                           : rng_->Uniform(1.5, 3.5);
        break;
      }
    }
    // Side steps and backing up stay short in the mine's passages.
    if (mine_ && s.type != SegmentType::kForward && s.type != SegmentType::kStop) {
      duration *= 0.5;
    }
    s.t_end = t + duration;
    return s;
  }

 private:
  const MotionOptions& m_;
  Random* rng_;
  bool mine_;
  double speed_cap_ = 1.0;
};

// Integrates the operator's commands knot by knot with acceleration limits; holds the state
// that PlanMotion carries from one knot to the next.
class MotionPlanner {
 public:
  // Also starts the first segment (which may draw from rng).
  MotionPlanner(const ScenarioOptions& o, const MineRoute* route, double t_last, Random* rng,
                MotionPlan* plan)
      : m_(o.motion),
        mine_(o.scenario == Scenario::kMine),
        route_(route),
        rng_(rng),
        plan_(plan),
        gen_(o, rng),
        t_last_(t_last) {
    // Time after which no new motion starts, so the final standstill fits.
    const double final_decel = gen_.speed_cap() / m_.linear_acceleration_mps2 + 0.3;
    t_final_ = m_.final_stand_s > 0.0
                   ? o.duration_s - m_.final_stand_s - m_.gait_ramp_s - final_decel
                   : std::numeric_limits<double>::infinity();
    StartFirstSegment();
  }

  const Eigen::Vector3d& pose() const { return pose_; }
  const Eigen::Vector3d& twist() const { return v_; }
  const CommandSegment& segment() const { return seg_; }

  // Advances the pose and twist from knot k (at time t) to knot k + 1.
  void Step(int k, double t) {
    // Next segment.
    if (!final_segment_ &&
        (t >= seg_.t_end || (seg_.type == SegmentType::kReturn && t >= t_final_))) {
      NextSegment(t);
    }

    const Eigen::Vector2d p = pose_.head<2>();
    const double c = std::cos(pose_.z()), s = std::sin(pose_.z());
    const Eigen::Vector2d v_W(c * v_.x() - s * v_.y(), s * v_.x() + c * v_.y());

    // Lab: turn back before the walls.
    if (!mine_ && seg_.type != SegmentType::kStop && seg_.type != SegmentType::kReturn &&
        !final_segment_) {
      TurnBackAtWalls(t, p, v_W);
    }

    // Mine: side steps, back-ups and turns end before they reach a wall; pursuit takes over.
    if (mine_ && seg_.type != SegmentType::kForward && seg_.type != SegmentType::kStop &&
        !final_segment_) {
      KeepOffMineWalls(t, p);
    }

    Track(Command(t, p));

    // A standing stop: still from when the velocity reached zero plus a gait ramp.
    if (seg_.type == SegmentType::kStop && seg_.stand && !stand_recorded_ && v_.isZero(0.0)) {
      RecordStand(k);
    }
  }

 private:
  // The first segment: the initial standstill, or a drawn command.
  void StartFirstSegment() {
    if (m_.initial_stand_s > 0.0) {
      seg_.type = SegmentType::kStop;
      seg_.stand = true;
      seg_.t_start = plan_->t0;
      seg_.t_end = m_.initial_stand_s + m_.gait_ramp_s;
      plan_->stands.push_back({plan_->t0, m_.initial_stand_s});
      stand_recorded_ = true;
    } else {
      seg_ = gen_.Draw(plan_->t0, 0.0, SegmentType::kForward);
    }
  }

  // Closes the current segment at t and records it in the plan.
  void EndSegment(double t) {
    seg_.t_end = t;
    plan_->segments.push_back(seg_);
  }

  // Ends the current segment at t; the next is the final standstill or a drawn command.
  void NextSegment(double t) {
    EndSegment(t);
    if (t >= t_final_) {
      seg_ = CommandSegment();
      seg_.type = SegmentType::kStop;
      seg_.stand = true;
      seg_.t_start = t;
      seg_.t_end = t_last_ + 1.0;
      final_segment_ = true;
    } else {
      seg_ = gen_.Draw(t, v_.head<2>().norm(), seg_.type);
      seg_.t_end = std::min(seg_.t_end, t_final_);
      if (mine_) {
        int si = 0;
        route_->Project(pose_.head<2>(), &si, route_hint_);
        const double half = 0.5 * route_->segments[si].width;
        lateral_offset_ = rng_->Uniform(-0.3, 0.3) * std::max(0.0, half - 1.0);
      }
    }
    stand_recorded_ = false;
  }

  // Starts a forward segment of 3–6 s (ending by t_final) at 0.3–0.8 m/s.
  void StartForward(double t) {
    seg_ = CommandSegment();
    seg_.type = SegmentType::kForward;
    seg_.t_start = t;
    seg_.t_end = std::min(t + rng_->Uniform(3.0, 6.0), t_final_);
    seg_.command = Eigen::Vector3d(rng_->Uniform(0.3, std::min(0.8, gen_.speed_cap())), 0.0, 0.0);
  }

  // Lab: past the room margin and moving outwards, switches to a return to the room centre.
  void TurnBackAtWalls(double t, const Eigen::Vector2d& p, const Eigen::Vector2d& v_W) {
    const double hx = 0.5 * m_.room_length_m - m_.room_margin_m;
    const double hy = 0.5 * m_.room_width_m - m_.room_margin_m;
    const bool outside = std::abs(p.x()) > hx || std::abs(p.y()) > hy;
    if (outside && p.dot(v_W) > 0.0) {
      EndSegment(t);
      seg_ = CommandSegment();
      seg_.type = SegmentType::kReturn;
      seg_.t_start = t;
      seg_.t_end = std::numeric_limits<double>::infinity();
    }
  }

  // Mine: close to a wall, ends the segment and walks on along the route.
  void KeepOffMineWalls(double t, const Eigen::Vector2d& p) {
    int si = 0;
    const double s_now = route_->Project(p, &si, route_hint_);
    const double off = (route_->PointAt(s_now) - p).norm();
    if (off > 0.5 * route_->segments[si].width - 1.2) {
      EndSegment(t);
      StartForward(t);
      lateral_offset_ = 0.0;
    }
  }

  // The command to track at t: the segment's own, or steering for a return or the mine route.
  Eigen::Vector3d Command(double t, const Eigen::Vector2d& p) {
    if (seg_.type == SegmentType::kReturn) return ReturnCommand(t, p);
    if (mine_ && seg_.type == SegmentType::kForward) return PursuitCommand(p);
    return seg_.command;
  }

  // Lab return: turns towards the room centre, then starts a forward segment.
  Eigen::Vector3d ReturnCommand(double t, const Eigen::Vector2d& p) {
    const double err = WrapAngle(std::atan2(-p.y(), -p.x()) - pose_.z());
    if (std::abs(err) < 0.25) {
      // Facing the room centre: walk towards it.
      EndSegment(t);
      StartForward(t);
      return seg_.command;
    }
    return Eigen::Vector3d(0.15, 0.0, std::clamp(1.5 * err, -0.7, 0.7));
  }

  // Pure pursuit of a point 2.5 m ahead on the route (plus a lateral offset).
  Eigen::Vector3d PursuitCommand(const Eigen::Vector2d& p) {
    int si = 0;
    const double s_now = route_->Project(p, &si, route_hint_);
    route_hint_ = si;
    int ti = 0;
    const Eigen::Vector2d on_route = route_->PointAt(s_now + 2.5, &ti);
    const Eigen::Vector2d dir = (route_->segments[ti].b - route_->segments[ti].a).normalized();
    const Eigen::Vector2d target = on_route + lateral_offset_ * Eigen::Vector2d(-dir.y(), dir.x());
    const Eigen::Vector2d d = target - p;
    const double err = WrapAngle(std::atan2(d.y(), d.x()) - pose_.z());
    return Eigen::Vector3d(seg_.command.x() * std::max(0.3, std::cos(err)), 0.0,
                           std::clamp(1.2 * err, -m_.max_yaw_rate_radps, m_.max_yaw_rate_radps));
  }

  // Tracks cmd over one knot interval and integrates the pose at the mid-interval yaw.
  void Track(const Eigen::Vector3d& cmd) {
    // Acceleration-limited tracking of the command (exactly zero once stopped).
    Eigen::Vector2d dv = cmd.head<2>() - v_.head<2>();
    const double lim = m_.linear_acceleration_mps2 * plan_->dt;
    if (dv.norm() > lim) dv *= lim / dv.norm();
    v_.head<2>() += dv;
    const double lim_w = m_.yaw_acceleration_radps2 * plan_->dt;
    v_.z() += std::clamp(cmd.z() - v_.z(), -lim_w, lim_w);
    if (cmd.isZero(0.0) && v_.norm() < 1e-12) v_.setZero();

    const double yaw_mid = pose_.z() + 0.5 * v_.z() * plan_->dt;
    pose_.x() += (std::cos(yaw_mid) * v_.x() - std::sin(yaw_mid) * v_.y()) * plan_->dt;
    pose_.y() += (std::sin(yaw_mid) * v_.x() + std::cos(yaw_mid) * v_.y()) * plan_->dt;
    pose_.z() += v_.z() * plan_->dt;
  }

  // Records the stand window of a standing stop whose velocity reached zero at knot k + 1.
  void RecordStand(int k) {
    const double t_zero = plan_->KnotTime(k + 1);
    const double t_a = t_zero + m_.gait_ramp_s;
    const double t_b = final_segment_ ? t_last_ + 1.0 : seg_.t_end - m_.gait_ramp_s;
    if (t_b - t_a >= 0.5) plan_->stands.push_back({t_a, t_b});
    stand_recorded_ = true;
  }

  const MotionOptions& m_;
  const bool mine_;
  const MineRoute* route_;
  Random* rng_;
  MotionPlan* plan_;
  CommandGenerator gen_;
  const double t_last_;
  double t_final_ = 0.0;
  Eigen::Vector3d pose_ = Eigen::Vector3d::Zero();  // x, y, yaw
  Eigen::Vector3d v_ = Eigen::Vector3d::Zero();     // vx, vy, ωz (heading frame)
  CommandSegment seg_;
  bool stand_recorded_ = false;
  bool final_segment_ = false;
  double lateral_offset_ = 0.0;  // mine: preferred offset from the route centre line
  int route_hint_ = 0;
};

}  // namespace

MotionPlan PlanMotion(const ScenarioOptions& o, const MineRoute* route, Random* rng) {
  const bool mine = o.scenario == Scenario::kMine;
  CHECK(!mine || (route != nullptr && !route->segments.empty()));
  MotionPlan plan;
  plan.dt = o.motion.knot_spacing_s;
  plan.t0 = -1.0;
  const double t_last = o.duration_s + 1.0;
  const int n = static_cast<int>(std::ceil((t_last - plan.t0) / plan.dt)) + 1;
  MotionPlanner planner(o, route, t_last, rng, &plan);

  plan.pose.reserve(n);
  plan.twist.reserve(n);
  for (int k = 0; k < n; ++k) {
    const double t = plan.KnotTime(k);
    plan.pose.push_back(planner.pose());
    plan.twist.push_back(planner.twist());
    if (k == n - 1) break;
    planner.Step(k, t);
  }
  plan.segments.push_back(planner.segment());
  return plan;
}

// ---------------------------------------------------------------------------------------------
// Base trajectory

void EulerZyxKinematics(const Jet2& yaw, const Jet2& pitch, const Jet2& roll, Eigen::Matrix3d* R,
                        Eigen::Vector3d* omega_B, Eigen::Vector3d* alpha_B) {
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw.v, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d Ry =
      Eigen::AngleAxisd(pitch.v, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(roll.v, Eigen::Vector3d::UnitX()).toRotationMatrix();
  *R = Rz * Ry * Rx;
  // ω_B = Rxᵀ(Ryᵀ ψ̇ e_z + θ̇ e_y) + φ̇ e_x; d/dt Rᵀ = −[ω_axis]× Rᵀ for a fixed-axis rotation.
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ(), ey = Eigen::Vector3d::UnitY(),
                        ex = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d w1 = Ry.transpose() * ez * yaw.d1;
  const Eigen::Vector3d w1_dot = Ry.transpose() * ez * yaw.d2 - (pitch.d1 * ey).cross(w1);
  const Eigen::Vector3d w2 = w1 + pitch.d1 * ey;
  const Eigen::Vector3d w2_dot = w1_dot + pitch.d2 * ey;
  const Eigen::Vector3d rx_w2 = Rx.transpose() * w2;
  *omega_B = rx_w2 + roll.d1 * ex;
  *alpha_B = Rx.transpose() * w2_dot - (roll.d1 * ex).cross(rx_w2) + roll.d2 * ex;
}

BaseTrajectory::BaseTrajectory(QuinticBSpline x, QuinticBSpline y, QuinticBSpline z,
                               QuinticBSpline yaw, QuinticBSpline roll, QuinticBSpline pitch,
                               QuinticBSpline phase, std::vector<Oscillation> oscillations)
    : x_(std::move(x)),
      y_(std::move(y)),
      z_(std::move(z)),
      yaw_(std::move(yaw)),
      roll_(std::move(roll)),
      pitch_(std::move(pitch)),
      phase_(std::move(phase)),
      oscillations_(std::move(oscillations)) {}

BaseState BaseTrajectory::Evaluate(double t) const {
  const Jet2 phase = phase_.Evaluate(t);
  Jet2 ch[kNumChannels];
  ch[kZ] = z_.Evaluate(t);
  ch[kYaw] = yaw_.Evaluate(t);
  ch[kRoll] = roll_.Evaluate(t);
  ch[kPitch] = pitch_.Evaluate(t);
  for (const Oscillation& o : oscillations_) {
    const Jet2 amp = o.amplitude.Evaluate(t);
    if (amp.v == 0.0 && amp.d1 == 0.0 && amp.d2 == 0.0) continue;
    const double w = 2.0 * M_PI * o.harmonic;
    const Jet2 arg(w * phase.v + o.phase0, w * phase.d1, w * phase.d2);
    ch[o.channel] += amp * Cos(arg);
  }
  // Surge and lateral sway live in the heading frame.
  const Jet2 cy = Cos(ch[kYaw]), sy = Sin(ch[kYaw]);
  const Jet2 x = x_.Evaluate(t) + cy * ch[kSurge] - sy * ch[kLateral];
  const Jet2 y = y_.Evaluate(t) + sy * ch[kSurge] + cy * ch[kLateral];

  BaseState s;
  s.t = t;
  s.p_W_B = Eigen::Vector3d(x.v, y.v, ch[kZ].v);
  s.v_W_B = Eigen::Vector3d(x.d1, y.d1, ch[kZ].d1);
  s.a_W_B = Eigen::Vector3d(x.d2, y.d2, ch[kZ].d2);
  EulerZyxKinematics(ch[kYaw], ch[kPitch], ch[kRoll], &s.R_W_B, &s.omega_B, &s.alpha_B);
  s.yaw = ch[kYaw].v;
  s.pitch = ch[kPitch].v;
  s.roll = ch[kRoll].v;
  s.phase = phase.v;
  s.phase_rate = phase.d1;
  return s;
}

double BaseTrajectory::TimeOfPhase(double phase) const {
  double lo = phase_.t_begin(), hi = phase_.t_end();
  if (phase_.Value(lo) >= phase) return lo;
  if (phase_.Value(hi) < phase) return hi;
  for (int it = 0; it < 80 && hi - lo > 1e-12; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (phase_.Value(mid) >= phase) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  return hi;
}

}  // namespace sim
}  // namespace vikd
