#include "vikd/simulation/board_slip.h"

#include <glog/logging.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace vikd {
namespace sim {

BoardDrift::BoardDrift(std::vector<BoardSlide> slides) : slides_(std::move(slides)) {
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < slides_.size(); ++i) {
    const BoardSlide& b = slides_[i];
    CHECK_GT(b.duration, 0.0);
    if (i > 0) CHECK_GE(b.t_start, slides_[i - 1].t_start + slides_[i - 1].duration);
    offset_before_.push_back(s);
    s += 0.5 * b.peak_speed * b.duration * b.direction;
  }
}

void BoardDrift::Evaluate(double t, Eigen::Vector3d* s, Eigen::Vector3d* v,
                          Eigen::Vector3d* a) const {
  s->setZero();
  v->setZero();
  a->setZero();
  // The last slide that started at or before t.
  const auto it = std::upper_bound(slides_.begin(), slides_.end(), t,
                                   [](double x, const BoardSlide& b) { return x < b.t_start; });
  if (it == slides_.begin()) return;
  const size_t i = static_cast<size_t>(it - slides_.begin()) - 1;
  const BoardSlide& b = slides_[i];
  const double tau = std::min(t - b.t_start, b.duration);
  const double w = M_PI / b.duration;
  // ṡ = u sin²(wτ) = u (1 − cos 2wτ) / 2, integrated and differentiated in closed form.
  const double dist = 0.5 * b.peak_speed * (tau - std::sin(2.0 * w * tau) / (2.0 * w));
  s->head<2>() = offset_before_[i] + dist * b.direction;
  if (t - b.t_start < b.duration) {
    const double sn = std::sin(w * tau);
    v->head<2>() = b.peak_speed * sn * sn * b.direction;
    a->head<2>() = b.peak_speed * w * std::sin(2.0 * w * tau) * b.direction;
  }
}

BaseState BoardDrift::Apply(const BaseState& planned) const {
  if (slides_.empty()) return planned;
  Eigen::Vector3d s, v, a;
  Evaluate(planned.t, &s, &v, &a);
  BaseState st = planned;
  st.p_W_B += s;
  st.v_W_B += v;
  st.a_W_B += a;
  return st;
}

std::vector<BoardSlide> SampleBoardSlides(const TerrainOptions& o, const Scene& scene,
                                          const BaseTrajectory& base, double duration_s,
                                          Random* rng) {
  std::vector<BoardSlide> slides;
  if (o.board_slip_rate_hz <= 0.0) return slides;
  constexpr double kStep = 0.01;     // Poisson process on a 10 ms grid
  constexpr double kMinGap = 0.1;    // between one slide's end and the next start
  constexpr double kMinSpeed = 0.1;  // no slide while standing or barely moving
  const double p_start = o.board_slip_rate_hz * kStep;
  double next_allowed = 0.0;
  for (double t = 0.0; t < duration_s; t += kStep) {
    if (t < next_allowed) continue;
    const BaseState st = base.Evaluate(t);
    const Eigen::Vector2d v = st.v_W_B.head<2>();
    if (v.norm() < kMinSpeed) continue;
    if (scene.terrain.TypeAt(st.p_W_B.head<2>()) != TerrainType::kSlippery) continue;
    if (!rng->Bernoulli(p_start)) continue;
    BoardSlide b;
    b.t_start = t;
    b.duration = rng->Uniform(o.min_board_slip_duration_s, o.max_board_slip_duration_s);
    b.peak_speed = rng->Uniform(o.min_board_slip_speed_mps, o.max_board_slip_speed_mps);
    const double angle =
        std::atan2(-v.y(), -v.x()) + rng->Uniform(-1.0, 1.0) * o.board_slip_max_angle_rad;
    b.direction = Eigen::Vector2d(std::cos(angle), std::sin(angle));
    slides.push_back(b);
    next_allowed = t + b.duration + kMinGap;
  }
  return slides;
}

}  // namespace sim
}  // namespace vikd
