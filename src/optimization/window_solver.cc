#include "vikd/optimization/window_solver.h"

#include <glog/logging.h>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>

#include "vikd/factors/tangent_sparsity.h"
#include "vikd/optimization/unit_system.h"

namespace vikd {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

bool GaussNewtonOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (max_iterations < 1) return fail("gauss_newton.max_iterations must be >= 1");
  if (!(min_relative_decrease < 1) || std::isnan(min_relative_decrease)) {
    return fail("gauss_newton.min_relative_decrease must be < 1 (negative: accept every step)");
  }
  if (!(function_tolerance >= 0)) return fail("gauss_newton.function_tolerance must be >= 0");
  if (!(max_time_s >= 0)) return fail("gauss_newton.max_time_s must be >= 0");
  return true;
}

// The Hessian is laid out in units: a pose block is two units (position, rotation), any
// other block one. Factors that declare unused coordinates (TangentSparsity) couple only the
// units they use. The structure of a window is the unit sizes, in base order (see Solve), and
// the unit pairs that share a factor; equal structures share the ordering, the matrix layout
// and the symbolic factorization.
struct GaussNewtonWindowSolver::Impl {
  struct Unit {
    int block = 0;   // base block index
    int offset = 0;  // first tangent coordinate within the block
    int size = 0;
  };
  struct UnitRef {
    int pos = 0;     // elimination position of the unit (its base index until the layout is known)
    int column = 0;  // first column within the factor's Jacobian of its block
    int size = 0;
    int block = 0;  // index of the block within the factor
  };

  UnitSystem sys;

  // Per-solve scratch.
  std::vector<int> blocks;         // base order: block slots
  std::vector<int> first_unit;     // per base block: its first base unit (plus an end entry)
  std::vector<Unit> units;         // base order
  std::vector<int> index_of_slot;  // block slot -> base index (negative: not in the system)
  std::vector<int> new_sizes;
  std::vector<UnitRef> refs;        // used units of every factor, factor order
  std::vector<size_t> factor_refs;  // per factor: start in refs (plus one end entry)
  Eigen::VectorXd g;
  std::vector<double> backup;
  FactorLinearization lin;

  // The steps of GaussNewtonWindowSolver::Solve.
  int Prepare(const WindowProblem& window, const std::vector<double*>& order, bool fill_reducing,
              Clock::time_point t_start, GaussNewtonSummary* summary);
  int CollectBlocks(const WindowProblem& window, const std::vector<double*>& order);
  void BuildUnits(const std::vector<BlockSlot>& slots, int nb);
  bool CollectFactorUnits(const WindowProblem& window, bool same_sizes);
  void Reanalyze(bool same_sizes, bool fill_reducing);
  bool LinearizeAndAssemble(const WindowProblem& window, double* cost, std::string* message);
  void AssembleFactor(size_t r_begin, size_t r_end);
  bool ApplyStep(const std::vector<BlockSlot>& slots, const Eigen::VectorXd& delta);
  void RestoreBlocks(const std::vector<BlockSlot>& slots);
};

// Lays out the blocks, units and used units of the factors, and redoes the analysis when the
// cached one does not cover them. Returns the number of variable blocks (0: nothing to solve).
int GaussNewtonWindowSolver::Impl::Prepare(const WindowProblem& window,
                                           const std::vector<double*>& order, bool fill_reducing,
                                           Clock::time_point t_start, GaussNewtonSummary* summary) {
  const int nb = CollectBlocks(window, order);
  if (nb == 0) return 0;
  BuildUnits(window.slots(), nb);
  const bool same_sizes = sys.analyzed() && new_sizes == sys.sizes();
  const bool contained = CollectFactorUnits(window, same_sizes);
  const auto t_key = Clock::now();
  // A pattern contained in the cached one reuses it (the missing couplings are explicit zeros):
  // a leg-odometry gap moving through the window then does not force a new analysis per update.
  // Otherwise the new analysis covers the union with the cached pattern when that stays small,
  // so alternating patterns converge to one superset.
  if (!contained) {
    Reanalyze(same_sizes, fill_reducing);
    summary->reanalyzed = true;
  }
  summary->analyze_s = Seconds(t_key, Clock::now());
  summary->layout_s = Seconds(t_start, t_key);
  summary->dimension = sys.dimension();
  for (UnitRef& r : refs) r.pos = sys.Position(r.pos);
  return nb;
}

// Fills `blocks` (base order) and `index_of_slot`; returns the number of variable blocks.
int GaussNewtonWindowSolver::Impl::CollectBlocks(const WindowProblem& window,
                                                 const std::vector<double*>& order) {
  // Variable blocks with factors: unlisted ones first (first-seen in factor order), then
  // `order`. Per-block scratch is indexed by the window's block slots (no pointer hashing).
  const std::vector<BlockSlot>& slots = window.slots();
  constexpr int kUnseen = -1, kListed = -2, kListedUsed = -3;
  std::vector<int>& index_of = index_of_slot;
  index_of.assign(slots.size(), kUnseen);
  for (double* b : order) {
    if (window.HasBlock(b)) index_of[static_cast<size_t>(window.SlotOf(b))] = kListed;
  }
  blocks.clear();
  for (const auto& [id, f] : window.factors()) {
    for (int slot : f.block_slots) {
      int& t = index_of[static_cast<size_t>(slot)];
      if (slots[static_cast<size_t>(slot)].constant || t >= 0 || t == kListedUsed) continue;
      if (t == kListed) {
        t = kListedUsed;
      } else {
        t = static_cast<int>(blocks.size());
        blocks.push_back(slot);
      }
    }
  }
  for (double* b : order) {
    if (!window.HasBlock(b)) continue;
    const int slot = window.SlotOf(b);
    int& t = index_of[static_cast<size_t>(slot)];
    if (t == kListedUsed) {
      t = static_cast<int>(blocks.size());
      blocks.push_back(slot);
    }
  }
  return static_cast<int>(blocks.size());
}

// Splits the `nb` variable blocks into units: `units`, `first_unit` and `new_sizes`.
void GaussNewtonWindowSolver::Impl::BuildUnits(const std::vector<BlockSlot>& slots, int nb) {
  units.clear();
  first_unit.resize(nb + 1);
  new_sizes.clear();
  for (int i = 0; i < nb; ++i) {
    first_unit[i] = static_cast<int>(units.size());
    // Units of 3 (a pose: position and rotation; an IMU bias: accelerometer and gyroscope),
    // which the assembly handles with fixed-size kernels; other sizes are one unit.
    const BlockSpec& spec = slots[static_cast<size_t>(blocks[i])].spec;
    const int n = spec.tangent_size;
    CHECK(n <= 32 && spec.ambient_size <= 32) << "block too large for the solver";
    if (n % 3 == 0) {
      for (int off = 0; off < n; off += 3) units.push_back({i, off, 3});
    } else {
      units.push_back({i, 0, n});
    }
  }
  first_unit[nb] = static_cast<int>(units.size());
  for (const Unit& u : units) new_sizes.push_back(u.size);
}

// Fills `refs` and `factor_refs`; returns whether the cached pattern (valid when `same_sizes`)
// contains all their couplings.
bool GaussNewtonWindowSolver::Impl::CollectFactorUnits(const WindowProblem& window,
                                                       bool same_sizes) {
  // Used units of every factor (base unit indices for now), and whether the cached pattern
  // contains all their couplings.
  refs.clear();
  factor_refs.clear();
  bool contained = same_sizes;
  for (const auto& [id, f] : window.factors()) {
    const size_t first = refs.size();
    factor_refs.push_back(first);
    for (size_t k = 0; k < f.blocks.size(); ++k) {
      const int bi = index_of_slot[static_cast<size_t>(f.block_slots[k])];
      if (bi < 0) continue;
      for (int u = first_unit[bi]; u < first_unit[bi + 1]; ++u) {
        const Unit& unit = units[u];
        const uint32_t unit_mask = AllTangentCoordinates(unit.size) << unit.offset;
        if ((f.used_tangent_masks[k] & unit_mask) == 0) continue;
        refs.push_back({u, unit.offset, unit.size, static_cast<int>(k)});
      }
    }
    for (size_t a = first; contained && a < refs.size(); ++a) {
      for (size_t c = a + 1; c < refs.size(); ++c) {
        if (!sys.HasPair(sys.Position(refs[a].pos), sys.Position(refs[c].pos))) {
          contained = false;
          break;
        }
      }
    }
  }
  factor_refs.push_back(refs.size());
  return contained;
}

// Makes the key of the new structure (merged with the cached pairs when that stays small) and
// analyzes it.
void GaussNewtonWindowSolver::Impl::Reanalyze(bool same_sizes, bool fill_reducing) {
  const int nu = static_cast<int>(units.size());
  std::vector<int64_t> wanted;
  for (size_t fi = 0; fi + 1 < factor_refs.size(); ++fi) {
    for (size_t a = factor_refs[fi]; a < factor_refs[fi + 1]; ++a) {
      for (size_t c = a + 1; c < factor_refs[fi + 1]; ++c) {
        const int i = std::min(refs[a].pos, refs[c].pos);
        const int j = std::max(refs[a].pos, refs[c].pos);
        wanted.push_back(static_cast<int64_t>(i) * nu + j);
      }
    }
  }
  std::sort(wanted.begin(), wanted.end());
  wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
  if (same_sizes) {
    sys.AnalyzeMerged(new_sizes, std::move(wanted), fill_reducing);
  } else {
    sys.Analyze(new_sizes, std::move(wanted), fill_reducing);
  }
}

// Linearizes every factor and assembles H and g; the total cost in `cost`. False, with
// `message`, when a factor fails to evaluate.
bool GaussNewtonWindowSolver::Impl::LinearizeAndAssemble(const WindowProblem& window, double* cost,
                                                         std::string* message) {
  sys.SetZero();
  g.setZero(sys.dimension());
  double c = 0.0;
  size_t fi = 0;
  for (const auto& [id, f] : window.factors()) {
    const size_t r_begin = factor_refs[fi], r_end = factor_refs[fi + 1];
    ++fi;
    if (!window.Linearize(f, &lin)) {
      *message = "factor '" + f.type + "' failed to evaluate or is not finite";
      return false;
    }
    c += lin.cost;
    AssembleFactor(r_begin, r_end);
  }
  *cost = c;
  return true;
}

// Adds the linearization in `lin` (used units refs[r_begin, r_end)) to g and to H.
void GaussNewtonWindowSolver::Impl::AssembleFactor(size_t r_begin, size_t r_end) {
  const int nr = lin.num_residuals();
  const auto r = lin.r();
  for (size_t a = r_begin; a < r_end; ++a) {
    const UnitRef& ua = refs[a];
    const auto Ja = lin.J(ua.block).middleCols(ua.column, ua.size);
    g.segment(sys.ColStart(ua.pos), ua.size).noalias() += Ja.transpose() * r;
    for (size_t b = r_begin; b < r_end; ++b) {
      const UnitRef& ub = refs[b];
      if (ub.pos < ua.pos) continue;  // upper triangle: row position ≤ column position
      sys.AddProduct(ua.pos, ub.pos, lin.data(ua.block) + ua.column, lin.cols(ua.block),
                     lin.data(ub.block) + ub.column, lin.cols(ub.block), nr);
    }
  }
}

// Saves the variable blocks in `backup` and moves them by `delta` (elimination positions);
// false when a block's Plus fails.
bool GaussNewtonWindowSolver::Impl::ApplyStep(const std::vector<BlockSlot>& slots,
                                              const Eigen::VectorXd& delta) {
  backup.clear();
  for (int slot : blocks) {
    const BlockSlot& bs = slots[static_cast<size_t>(slot)];
    backup.insert(backup.end(), bs.block, bs.block + bs.spec.ambient_size);
  }
  const int nb = static_cast<int>(blocks.size());
  bool ok = true;
  double d[32];
  for (int i = 0; i < nb && ok; ++i) {
    const BlockSlot& bs = slots[static_cast<size_t>(blocks[i])];
    for (int u = first_unit[i]; u < first_unit[i + 1]; ++u) {
      const Unit& unit = units[u];
      const double* src = delta.data() + sys.ColStart(sys.Position(u));
      std::copy(src, src + unit.size, d + unit.offset);
    }
    double x_new[32];
    ok = bs.spec.Plus(bs.block, d, x_new);
    std::copy(x_new, x_new + bs.spec.ambient_size, bs.block);
  }
  return ok;
}

// Restores the variable blocks from `backup` (undoes ApplyStep).
void GaussNewtonWindowSolver::Impl::RestoreBlocks(const std::vector<BlockSlot>& slots) {
  size_t k = 0;
  for (int slot : blocks) {
    const BlockSlot& bs = slots[static_cast<size_t>(slot)];
    std::copy(backup.begin() + static_cast<std::ptrdiff_t>(k),
              backup.begin() + static_cast<std::ptrdiff_t>(k + bs.spec.ambient_size), bs.block);
    k += static_cast<size_t>(bs.spec.ambient_size);
  }
}

GaussNewtonWindowSolver::GaussNewtonWindowSolver(const GaussNewtonOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  impl_->sys.SetSupernodal(options_.factorization ==
                           GaussNewtonOptions::Factorization::kSupernodal);
}

GaussNewtonWindowSolver::~GaussNewtonWindowSolver() = default;

int64_t GaussNewtonWindowSolver::analyses() const { return impl_->sys.analyses(); }

bool GaussNewtonWindowSolver::Solve(WindowProblem& window, const std::vector<double*>& order,
                                    GaussNewtonSummary* summary) {
  CHECK(summary != nullptr);
  *summary = GaussNewtonSummary();
  Impl& s = *impl_;
  const auto t_start = Clock::now();
  if (s.Prepare(window, order, options_.fill_reducing_ordering, t_start, summary) == 0) {
    summary->success = true;
    summary->message = "no variable blocks";
    return true;
  }
  const std::vector<BlockSlot>& slots = window.slots();
  double cost = 0.0;
  bool have_linearization = false;
  for (int iter = 0; iter < options_.max_iterations; ++iter) {
    if (iter > 0 && options_.max_time_s > 0 &&
        Seconds(t_start, Clock::now()) > options_.max_time_s) {
      break;
    }
    // Linearize and assemble.
    const auto t_lin = Clock::now();
    if (!s.LinearizeAndAssemble(window, &cost, &summary->message)) {
      summary->success = iter > 0;  // earlier accepted steps stand
      return summary->success;
    }
    if (!have_linearization) summary->initial_cost = cost;
    have_linearization = true;
    const auto t_fact = Clock::now();
    summary->linearize_s += Seconds(t_lin, t_fact);

    // Solve H δ = −g.
    if (!s.sys.Factorize()) {
      summary->message = "window Hessian is not positive definite";
      summary->success = iter > 0;
      summary->final_cost = cost;
      return summary->success;
    }
    Eigen::VectorXd delta;
    s.sys.Solve(-s.g, &delta);
    summary->factorize_s += Seconds(t_fact, Clock::now());
    summary->factor_nonzeros = s.sys.FactorNonzeros();
    const double model_decrease = -0.5 * s.g.dot(delta);
    ++summary->iterations;
    if (!delta.allFinite()) {
      summary->message = "non-finite Gauss-Newton step";
      summary->success = iter > 0;
      summary->final_cost = cost;
      return summary->success;
    }
    if (!(model_decrease > 0.0)) {
      summary->message = "converged: the linear model predicts no decrease";
      break;
    }

    // Apply the step, evaluate, accept or restore.
    const auto t_step = Clock::now();
    bool ok = s.ApplyStep(slots, delta);
    double new_cost = 0.0;
    ok = ok && window.TotalCost(&new_cost);
    const double ratio = ok ? (cost - new_cost) / model_decrease : -1.0;
    summary->step_s += Seconds(t_step, Clock::now());
    if (!(ratio >= options_.min_relative_decrease)) {
      s.RestoreBlocks(slots);
      summary->message =
          "step rejected (actual / predicted decrease " + std::to_string(ratio) + ")";
      break;
    }
    ++summary->accepted_steps;
    const double decrease = cost - new_cost;
    cost = new_cost;
    if (decrease <= options_.function_tolerance * std::max(cost + decrease, 0.0)) {
      summary->message = "converged: function tolerance";
      break;
    }
  }
  summary->final_cost = cost;
  summary->success = true;
  if (summary->message.empty()) summary->message = "iteration limit";
  return true;
}

}  // namespace vikd
