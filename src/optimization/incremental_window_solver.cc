#include "vikd/optimization/incremental_window_solver.h"

#include <glog/logging.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <deque>
#include <functional>
#include <map>
#include <sstream>
#include <unordered_map>

#include "vikd/factors/tangent_sparsity.h"
#include "vikd/optimization/unit_system.h"

namespace vikd {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// A unit: 3 tangent coordinates of a block (poses, biases), or a whole block of another size,
// as in GaussNewtonWindowSolver.
struct UnitKey {
  const double* block = nullptr;
  int offset = 0;
  int slot = -1;  // the block's slot in the window (for array lookups; not part of the key)
  bool operator==(const UnitKey& o) const { return block == o.block && offset == o.offset; }
};
struct UnitKeyHash {
  size_t operator()(const UnitKey& k) const {
    return std::hash<const void*>()(k.block) ^
           (static_cast<size_t>(k.offset) * 0x9e3779b97f4a7c15u);
  }
};
using UnitMap = std::unordered_map<UnitKey, int, UnitKeyHash>;

// Units of a block of tangent size n: (offset, size) pairs.
template <typename Visit>
void ForEachUnit(int n, uint32_t used_mask, Visit&& visit) {
  if (n % 3 == 0) {
    for (int off = 0; off < n; off += 3) {
      if ((used_mask & (AllTangentCoordinates(3) << off)) != 0) visit(off, 3);
    }
  } else if ((used_mask & AllTangentCoordinates(n)) != 0) {
    visit(0, n);
  }
}

// g[0, size) += scale · J(:, col : col + size)ᵀ r for a row-major J of `rows` × `stride`. The
// units are 3 columns wide (or a small whole block), where a library gemv costs more in
// dispatch than in arithmetic.
void AddTransposedProduct(const double* J, int stride, int rows, int col, int size, const double* r,
                          double scale, double* g) {
  if (size == 3) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0;
    for (int i = 0; i < rows; ++i) {
      const double* row = J + static_cast<ptrdiff_t>(i) * stride + col;
      s0 += row[0] * r[i];
      s1 += row[1] * r[i];
      s2 += row[2] * r[i];
    }
    g[0] += scale * s0;
    g[1] += scale * s1;
    g[2] += scale * s2;
    return;
  }
  for (int c = 0; c < size; ++c) {
    double sum = 0.0;
    for (int i = 0; i < rows; ++i) sum += J[static_cast<ptrdiff_t>(i) * stride + col + c] * r[i];
    g[c] += scale * sum;
  }
}

}  // namespace

bool IncrementalSolverOptions::IsValid(std::string* why) const {
  if (!gauss_newton.IsValid(why)) return false;
  if (!(relinearize_threshold >= 0) || !(relinearize_threshold_euclidean >= 0)) {
    if (why != nullptr) *why = "relinearization thresholds must be >= 0";
    return false;
  }
  if (max_newly_frozen_per_solve < 0 || max_newly_frozen_per_solve == 1) {
    if (why != nullptr) *why = "max_newly_frozen_per_solve must be 0 (no limit) or >= 2";
    return false;
  }
  return true;
}

struct IncrementalWindowSolver::Impl {
  using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  // A frozen factor: its corrected tangent Jacobians at the freeze.
  struct Frozen {
    std::vector<RowMatrix> J;            // per block (0 columns for constant blocks)
    std::vector<Eigen::VectorXd> x_lin;  // per block: its value at the freeze (empty: constant)
    std::vector<int> slots;              // per block: its window slot
    double weight = 1.0;                 // √ρ' at the freeze (1 without a robust loss)
  };
  // A frozen node: its columns of L and the rows below them.
  struct Record {
    std::vector<double*> node_blocks;  // the node's blocks at the freeze, present or not
    std::vector<double*> blocks;       // those in the window
    std::vector<int> slots;            // of `blocks`
    std::vector<UnitKey> own, rest;
    std::vector<int> own_size, rest_size;
    int own_dim = 0;
    Eigen::MatrixXd Ltt;  // lower triangular, own × own
    Eigen::MatrixXd Lrt;  // rest × own
  };
  // Where a block's tangent coordinates live in the combined vector [F | T].
  // Fixed storage: laid out every solve, so it must not allocate.
  struct VarBlock {
    static constexpr int kMaxUnits = 11;  // tangent size ≤ 32 (ApplyStep)
    int slot = 0;
    int num_units = 0;
    std::array<std::pair<int, int>, kMaxUnits> units;  // (offset in block, combined index)
    std::array<int, kMaxUnits> unit_sizes;             // 3, or the whole block
    void Add(int offset, int index, int size) {
      CHECK_LT(num_units, kMaxUnits);
      units[static_cast<size_t>(num_units)] = {offset, index};
      unit_sizes[static_cast<size_t>(num_units)] = size;
      ++num_units;
    }
  };
  struct Ref {  // a used unit of a factor's block
    int block = 0;
    int column = 0;
    int size = 0;
    int index = 0;  // trailing: base unit index, then position; frozen: combined index
  };

  // A reference value per window slot, so that the relinearization test of an update takes one
  // distance per block instead of one per (frozen factor, block): the distance of a factor's
  // x_lin to the reference is stored when the factor is frozen, and the triangle inequality
  // bounds its distance to the current value (ClearlyWithin's bound, so never looser).
  struct SlotRef {
    static constexpr int kMaxAmbient = 8;
    const double* block = nullptr;
    std::array<double, kMaxAmbient> x{};
    int pairs = 0;        // (frozen factor, block) pairs on the slot
    bool usable = false;  // false: the pairs take the per-factor test
    double c_eu = 0.0;    // max over the pairs of the reference's distance to their x_lin
    double c_ang = 0.0;
  };

  IncrementalSolverOptions options;
  std::vector<SlotRef> slot_refs;
  mutable std::vector<char> slot_within;  // per slot, this test: every pair on it is within
  // The cache.
  int64_t rebuilds = 0;
  std::string pending_reason;  // an Invalidate since the last solve
  std::deque<Record> records;
  std::map<FactorId, Frozen> frozen;  // ordered: diagnostics do not depend on hashing
  std::vector<char> frozen_slot;      // per window slot: the block belongs to a frozen node
  std::vector<UnitKey> boundary;      // units of T that the frozen part reaches, and their update
  std::vector<int> boundary_size;
  Eigen::MatrixXd D;

  // Per-solve layout.
  UnitSystem sys;
  int n_frozen_coords = 0;
  std::vector<UnitKey> t_units;
  std::vector<int> t_sizes;
  std::vector<int> t_block_of_unit;  // var_blocks index per trailing unit
  std::vector<int> t_first_unit;     // per slot: base index of the block's first trailing unit
  std::vector<int> f_first;          // per slot: combined index of a frozen block's coordinate 0
  std::vector<const WindowFactor*> live;  // valid until the window changes (within one solve)
  std::vector<Ref> live_refs;
  std::vector<size_t> live_begin;
  std::vector<const WindowFactor*> frozen_factors;
  std::vector<const Frozen*> frozen_lin;
  std::vector<Ref> frozen_refs;
  std::vector<size_t> frozen_begin;
  std::vector<int> boundary_pos;
  // Per record k: the combined scalar indices of its rest, rest_index[rest_begin[k]...).
  std::vector<int> rest_index;
  std::vector<size_t> rest_begin;
  std::vector<int> own_index;  // per record: first combined index of its own
  std::vector<VarBlock> var_blocks;
  Eigen::VectorXd g, rhs, delta;
  std::vector<double> backup;
  FactorLinearization lin;

  bool IsFrozen(int slot) const {
    return static_cast<size_t>(slot) < frozen_slot.size() && frozen_slot[static_cast<size_t>(slot)];
  }
  void SetFrozen(int slot, bool frozen_now) {
    if (static_cast<size_t>(slot) >= frozen_slot.size()) frozen_slot.resize(slot + 1, 0);
    frozen_slot[static_cast<size_t>(slot)] = frozen_now ? 1 : 0;
  }
  // The unit of a block that holds tangent coordinate `offset` (units of 3, or one).
  static int UnitOf(int tangent_size, int offset) { return tangent_size % 3 == 0 ? offset / 3 : 0; }
  // Trailing base unit / frozen combined index of a unit, −1 if it has none.
  int TrailingUnit(int slot, int tangent_size, int offset) const {
    const int first = t_first_unit[static_cast<size_t>(slot)];
    return first < 0 ? -1 : first + UnitOf(tangent_size, offset);
  }
  int FrozenCoordinate(int slot, int offset) const {
    const int first = f_first[static_cast<size_t>(slot)];
    return first < 0 ? -1 : first + offset;
  }

  void Clear() {
    records.clear();
    frozen.clear();
    slot_refs.clear();
    std::fill(frozen_slot.begin(), frozen_slot.end(), 0);
    boundary.clear();
    boundary_size.clear();
    D.resize(0, 0);
  }

  std::string Moved(const WindowProblem& window) const;
  // k > 0 when `leaving` (those still in the window) are exactly the blocks of the oldest k
  // frozen nodes; 0 otherwise.
  int AbsorbedRecords(const WindowProblem& window, const std::vector<double*>& leaving) const {
    std::vector<const double*> a;
    for (double* x : leaving) {
      if (window.HasBlock(x)) a.push_back(x);
    }
    std::sort(a.begin(), a.end());
    std::vector<const double*> b;
    for (size_t k = 0; k < records.size() && b.size() < a.size(); ++k) {
      b.insert(b.end(), records[k].blocks.begin(), records[k].blocks.end());
      std::vector<const double*> sorted = b;
      std::sort(sorted.begin(), sorted.end());
      if (sorted == a) return static_cast<int>(k) + 1;
    }
    return 0;
  }
  std::string Moved(const WindowProblem& window, const Frozen& fr,
                    const std::vector<char>* within = nullptr) const;
  bool ClearlyWithin(const BlockSlot& bs, const double* x_lin) const;
  static bool Distance(const BlockSpec& spec, const double* a, const double* b, double* eu,
                       double* ang);
  void AddPairs(const WindowProblem& window, const Frozen& fr);
  void RemovePairs(const Frozen& fr);
  bool AllSlotsWithin(const WindowProblem& window) const;
  std::string Validate(const WindowProblem& window, const std::vector<std::vector<double*>>& nodes,
                       int num_freezable) const;
  bool Prepare(const WindowProblem& window, const std::vector<std::vector<double*>>& nodes,
               int num_freezable, bool fill_reducing, IncrementalSummary* summary);
  bool FreezeNode(const WindowProblem& window, const std::vector<double*>& node);
  bool AssembleFront(const WindowProblem& window, const std::vector<FactorId>& ids,
                     const UnitMap& front_off, int dim, Eigen::MatrixXd* front);
  bool FreezeFactor(const WindowProblem& window, FactorId id, const WindowFactor& f);
  bool LayOut(const WindowProblem& window, const std::vector<std::vector<double*>>& nodes,
              bool fill_reducing, GaussNewtonSummary* summary);
  void LayOutFrozen(const std::vector<BlockSlot>& slots);
  void LayOutTrailing(const WindowProblem& window, const std::vector<std::vector<double*>>& nodes);
  void AddTrailingBlock(const std::vector<BlockSlot>& slots, int slot);
  bool CollectRefs(const WindowProblem& window);
  void AnalyzeTrailing(bool fill_reducing, GaussNewtonSummary* summary);
  bool ResolveIndices(const std::vector<BlockSlot>& slots);
  static bool RawResidual(const WindowFactor& f, Eigen::VectorXd* r);
  static bool FrozenResidual(const Frozen& fr, const WindowFactor& f, Eigen::VectorXd* r,
                             double* cost, double* scale);
  bool Assemble(const WindowProblem& window, double* cost, std::string* message);
  void SolveLinear();
  bool ApplyStep(const WindowProblem& window);
  void RestoreBlocks(const WindowProblem& window);
};

// Which block of a frozen factor moved by more than the threshold since the factor was frozen
// (empty: none). Both ends count: a frozen factor's Jacobians are stale when either moves.
std::string IncrementalWindowSolver::Impl::Moved(const WindowProblem& window) const {
  if (AllSlotsWithin(window)) return "";
  for (const auto& [id, fr] : frozen) {
    const std::string why = Moved(window, fr, &slot_within);
    if (!why.empty()) return why + " (factor " + std::to_string(id) + ")";
  }
  return "";
}

// `within` (optional): per slot, every pair on it is known to be within the thresholds.
std::string IncrementalWindowSolver::Impl::Moved(const WindowProblem& window, const Frozen& fr,
                                                 const std::vector<char>* within) const {
  const std::vector<BlockSlot>& slots = window.slots();
  for (size_t k = 0; k < fr.slots.size(); ++k) {
    if (fr.x_lin[k].size() == 0) continue;
    const size_t slot = static_cast<size_t>(fr.slots[k]);
    if (within != nullptr && slot < within->size() && (*within)[slot]) continue;
    const BlockSlot& bs = slots[slot];
    if (ClearlyWithin(bs, fr.x_lin[k].data())) continue;
    double d[32];
    if (!bs.spec.Minus(bs.block, fr.x_lin[k].data(), d)) return "Minus failed";
    for (int c = 0; c < bs.spec.tangent_size; ++c) {
      const bool rotation = bs.spec.manifold == BlockManifold::kPose && c >= 3;
      const double threshold =
          rotation ? options.relinearize_threshold : options.relinearize_threshold_euclidean;
      if (!(std::abs(d[c]) <= threshold)) {
        std::ostringstream os;
        os << "block " << k << " (coordinate " << c << ") of a frozen factor moved by "
           << std::abs(d[c]);
        return os.str();
      }
    }
  }
  return "";
}

// Upper bounds of the distance between two values of a block: `eu` the largest difference of
// a Euclidean coordinate (a pose's position; every tangent coordinate of Minus is at most it),
// `ang` (poses) a bound of the rotation angle of q_b⁻¹ q_a, 2·atan(|v| / w) ≤ 2|v| / w, which
// bounds every coordinate of its Log. False where no such bound is used: other manifolds,
// quaternions that are not unit or whose relative rotation has w ≤ 0 (the exact test decides).
bool IncrementalWindowSolver::Impl::Distance(const BlockSpec& spec, const double* a,
                                             const double* b, double* eu, double* ang) {
  *eu = 0.0;
  *ang = 0.0;
  if (spec.manifold != BlockManifold::kPose) {
    if (spec.tangent_size != spec.ambient_size) return false;
    for (int c = 0; c < spec.ambient_size; ++c) *eu = std::max(*eu, std::abs(a[c] - b[c]));
    return std::isfinite(*eu);
  }
  for (int c = 0; c < 3; ++c) *eu = std::max(*eu, std::abs(a[c] - b[c]));
  const Eigen::Map<const Eigen::Quaterniond> qa(a + 3), qb(b + 3);
  if (!(std::abs(qa.squaredNorm() - 1.0) < 1e-10 && std::abs(qb.squaredNorm() - 1.0) < 1e-10)) {
    return false;
  }
  const Eigen::Quaterniond q = qb.conjugate() * qa;
  if (!(q.w() > 0.0)) return false;
  *ang = 2.0 * q.vec().norm() / q.w();
  return std::isfinite(*eu) && std::isfinite(*ang);
}

// Registers the blocks of a newly frozen factor with their slots' references.
void IncrementalWindowSolver::Impl::AddPairs(const WindowProblem& window, const Frozen& fr) {
  const std::vector<BlockSlot>& slots = window.slots();
  for (size_t k = 0; k < fr.slots.size(); ++k) {
    if (fr.x_lin[k].size() == 0) continue;
    const size_t slot = static_cast<size_t>(fr.slots[k]);
    const BlockSlot& bs = slots[slot];
    if (slot_refs.size() <= slot) slot_refs.resize(slot + 1);
    SlotRef& ref = slot_refs[slot];
    if (ref.pairs == 0) {  // a fresh reference: the factor's own linearization point
      ref.block = bs.block;
      ref.usable = bs.spec.ambient_size <= SlotRef::kMaxAmbient;
      ref.c_eu = ref.c_ang = 0.0;
      if (ref.usable) std::copy(bs.block, bs.block + bs.spec.ambient_size, ref.x.begin());
    }
    ++ref.pairs;
    double eu = 0.0, ang = 0.0;
    if (!ref.usable || ref.block != bs.block ||
        !Distance(bs.spec, fr.x_lin[k].data(), ref.x.data(), &eu, &ang)) {
      ref.usable = false;
      continue;
    }
    ref.c_eu = std::max(ref.c_eu, eu);
    ref.c_ang = std::max(ref.c_ang, ang);
  }
}

void IncrementalWindowSolver::Impl::RemovePairs(const Frozen& fr) {
  for (size_t k = 0; k < fr.slots.size(); ++k) {
    const size_t slot = static_cast<size_t>(fr.slots[k]);
    if (fr.x_lin[k].size() == 0 || slot >= slot_refs.size()) continue;
    if (slot_refs[slot].pairs > 0) --slot_refs[slot].pairs;
  }
}

// Fills slot_within: a slot is within when the current value's distance to its reference plus
// the largest distance of a pair's x_lin to it is within the thresholds (0.99 of the rotation
// threshold, as ClearlyWithin). True when every slot with pairs is.
bool IncrementalWindowSolver::Impl::AllSlotsWithin(const WindowProblem& window) const {
  const std::vector<BlockSlot>& slots = window.slots();
  const double te = options.relinearize_threshold_euclidean * (1.0 - 1e-12);
  const double tr = 0.99 * options.relinearize_threshold;
  slot_within.assign(slot_refs.size(), 0);
  bool all = true;
  for (size_t slot = 0; slot < slot_refs.size(); ++slot) {
    const SlotRef& ref = slot_refs[slot];
    if (ref.pairs == 0) continue;
    double eu = 0.0, ang = 0.0;
    const bool within = ref.usable && slot < slots.size() && slots[slot].block == ref.block &&
                        Distance(slots[slot].spec, slots[slot].block, ref.x.data(), &eu, &ang) &&
                        eu + ref.c_eu <= te && ang + ref.c_ang <= tr;
    slot_within[slot] = within ? 1 : 0;
    all = all && within;
  }
  return all;
}

// A sufficient test that every tangent coordinate of block − x_lin is within the thresholds,
// without the logarithm (Distance's bounds). False means "test exactly".
bool IncrementalWindowSolver::Impl::ClearlyWithin(const BlockSlot& bs, const double* x_lin) const {
  double eu = 0.0, ang = 0.0;
  return Distance(bs.spec, bs.block, x_lin, &eu, &ang) &&
         eu <= options.relinearize_threshold_euclidean &&
         ang <= 0.99 * options.relinearize_threshold;
}

// Why the cache no longer describes the window (empty: it does).
std::string IncrementalWindowSolver::Impl::Validate(const WindowProblem& window,
                                                    const std::vector<std::vector<double*>>& nodes,
                                                    int num_freezable) const {
  if (static_cast<int>(records.size()) > num_freezable) return "fewer freezable nodes";
  const std::vector<BlockSlot>& slots = window.slots();
  for (size_t i = 0; i < records.size(); ++i) {
    const Record& rec = records[i];
    if (nodes[i] != rec.node_blocks) return "the frozen nodes changed";
    // Slots before hashing: a block still in its slot is still in the window.
    for (size_t k = 0; k < rec.blocks.size(); ++k) {
      const size_t slot = static_cast<size_t>(rec.slots[k]);
      if (slot >= slots.size() || slots[slot].block != rec.blocks[k]) {
        return "the frozen nodes changed";
      }
    }
    if (rec.blocks.size() == rec.node_blocks.size()) continue;
    for (double* b : rec.node_blocks) {
      if (std::find(rec.blocks.begin(), rec.blocks.end(), b) == rec.blocks.end() &&
          window.HasBlock(b)) {
        return "the frozen nodes changed";
      }
    }
  }
  const std::string moved = Moved(window);
  if (!moved.empty()) return moved;
  // Both maps are ordered by id: walk them together.
  size_t frozen_present = 0;
  auto it = frozen.begin();
  for (const auto& [id, f] : window.factors()) {
    while (it != frozen.end() && it->first < id) ++it;
    if (it != frozen.end() && it->first == id) {
      ++frozen_present;
      continue;
    }
    for (int slot : f.block_slots) {
      if (IsFrozen(slot)) return "a factor was added on a frozen node";
    }
  }
  if (frozen_present != frozen.size()) return "a frozen factor was removed";
  return "";
}

// Linearizes a factor that becomes frozen and stores its Jacobians.
bool IncrementalWindowSolver::Impl::FreezeFactor(const WindowProblem& window, FactorId id,
                                                 const WindowFactor& f) {
  if (!window.Linearize(f, &lin)) return false;
  Frozen fr;
  fr.J.resize(f.blocks.size());
  fr.x_lin.resize(f.blocks.size());
  fr.slots = f.block_slots;
  for (size_t k = 0; k < f.blocks.size(); ++k) {
    fr.J[k] = lin.J(k);
    if (!window.IsConstant(f.blocks[k])) {
      fr.x_lin[k] =
          Eigen::Map<const Eigen::VectorXd>(f.blocks[k], window.Spec(f.blocks[k]).ambient_size);
    }
  }
  if (f.loss != nullptr) {
    Eigen::VectorXd r;
    if (!RawResidual(f, &r)) return false;
    double rho[3];
    f.loss->Evaluate(r.squaredNorm(), rho);
    fr.weight = std::sqrt(std::max(rho[1], 0.0));
  }
  if (const auto it = frozen.find(id); it != frozen.end()) RemovePairs(it->second);
  AddPairs(window, fr);
  frozen[id] = std::move(fr);
  return true;
}

// The dense front of a node being frozen: the boundary update D and the normal equations of its
// new frozen factors `ids` (linearized and cached here), at the offsets `front_off`.
bool IncrementalWindowSolver::Impl::AssembleFront(const WindowProblem& window,
                                                  const std::vector<FactorId>& ids,
                                                  const UnitMap& front_off, int dim,
                                                  Eigen::MatrixXd* front) {
  Eigen::MatrixXd& A = *front;
  A = Eigen::MatrixXd::Zero(dim, dim);
  {
    std::vector<int> map;  // boundary scalar -> front scalar
    for (size_t i = 0; i < boundary.size(); ++i) {
      const int o = front_off.at(boundary[i]);
      for (int c = 0; c < boundary_size[i]; ++c) map.push_back(o + c);
    }
    const int nb = static_cast<int>(map.size());
    for (int j = 0; j < nb; ++j) {
      for (int i = 0; i < nb; ++i) A(map[i], map[j]) += D(i, j);
    }
  }
  for (FactorId id : ids) {
    const WindowFactor& f = window.factor(id);
    if (!FreezeFactor(window, id, f)) return false;
    const Frozen& fr = frozen.at(id);
    for (size_t a = 0; a < f.blocks.size(); ++a) {
      if (window.IsConstant(f.blocks[a])) continue;
      ForEachUnit(
          window.Spec(f.blocks[a]).tangent_size, f.used_tangent_masks[a], [&](int oa, int sa) {
            const int ia = front_off.at({f.blocks[a], oa});
            for (size_t b = 0; b < f.blocks.size(); ++b) {
              if (window.IsConstant(f.blocks[b])) continue;
              ForEachUnit(window.Spec(f.blocks[b]).tangent_size, f.used_tangent_masks[b],
                          [&](int ob, int sb) {
                            const int ib = front_off.at({f.blocks[b], ob});
                            A.block(ia, ib, sa, sb).noalias() +=
                                fr.J[a].middleCols(oa, sa).transpose() * fr.J[b].middleCols(ob, sb);
                          });
            }
          });
    }
  }
  return true;
}

// Eliminates one node into the cache: its new frozen factors and the boundary update D form a
// dense front [own | rest]; own is factored, and the Schur complement on rest is the new D.
bool IncrementalWindowSolver::Impl::FreezeNode(const WindowProblem& window,
                                               const std::vector<double*>& node) {
  Record rec;
  rec.node_blocks = node;
  for (double* b : node) {
    if (!window.HasBlock(b)) continue;
    rec.blocks.push_back(b);
    rec.slots.push_back(window.SlotOf(b));
  }
  for (int slot : rec.slots) SetFrozen(slot, true);
  // The front: own units, the boundary, then units the new frozen factors reach.
  std::vector<UnitKey> front;
  std::vector<int> front_size;
  UnitMap front_off;
  int dim = 0;
  auto add = [&](const UnitKey& u, int size) {
    if (front_off.count(u) != 0) return;
    front_off[u] = dim;
    front.push_back(u);
    front_size.push_back(size);
    dim += size;
  };
  for (double* b : rec.blocks) {
    if (window.IsConstant(b) || window.FactorsOf(b).empty()) continue;
    const int slot = window.SlotOf(b);
    ForEachUnit(window.Spec(b).tangent_size, 0xffffffffu, [&](int off, int size) {
      rec.own.push_back({b, off, slot});
      rec.own_size.push_back(size);
      add({b, off, slot}, size);
      rec.own_dim += size;
    });
  }
  for (size_t i = 0; i < boundary.size(); ++i) add(boundary[i], boundary_size[i]);
  std::vector<FactorId> ids;
  for (double* b : rec.blocks) {
    for (FactorId id : window.FactorsOf(b)) {
      if (frozen.count(id) == 0) ids.push_back(id);
    }
  }
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  for (FactorId id : ids) {
    const WindowFactor& f = window.factor(id);
    for (size_t k = 0; k < f.blocks.size(); ++k) {
      const double* b = f.blocks[k];
      if (window.IsConstant(b)) continue;
      const bool own = std::find(rec.blocks.begin(), rec.blocks.end(), b) != rec.blocks.end();
      const int slot = f.block_slots[k];
      if (!own && IsFrozen(slot)) return false;  // reaches back: cannot happen
      ForEachUnit(window.Spec(b).tangent_size, f.used_tangent_masks[k], [&](int off, int size) {
        add({b, off, slot}, size);
      });
    }
  }
  Eigen::MatrixXd A;
  if (!AssembleFront(window, ids, front_off, dim, &A)) return false;
  // Eliminate own (the first rec.own_dim coordinates of the front).
  const int no = rec.own_dim, nr = dim - no;
  if (no > 0) {
    Eigen::LLT<Eigen::MatrixXd> llt(A.topLeftCorner(no, no));
    if (llt.info() != Eigen::Success) return false;
    rec.Ltt = llt.matrixL();
    Eigen::MatrixXd X = A.topRightCorner(no, nr);
    rec.Ltt.triangularView<Eigen::Lower>().solveInPlace(X);
    rec.Lrt = X.transpose();
    D = A.bottomRightCorner(nr, nr);
    D.noalias() -= X.transpose() * X;
  } else {
    D = A;
  }
  if (!rec.Ltt.allFinite() || !D.allFinite()) return false;
  rec.rest.assign(front.begin() + static_cast<std::ptrdiff_t>(rec.own.size()), front.end());
  rec.rest_size.assign(front_size.begin() + static_cast<std::ptrdiff_t>(rec.own.size()),
                       front_size.end());
  boundary = rec.rest;
  boundary_size = rec.rest_size;
  records.push_back(std::move(rec));
  return true;
}

bool IncrementalWindowSolver::Impl::RawResidual(const WindowFactor& f, Eigen::VectorXd* r) {
  thread_local std::vector<const double*> params;
  params.assign(f.blocks.begin(), f.blocks.end());
  r->resize(f.cost->num_residuals());
  return f.cost->Evaluate(params.data(), r->data(), nullptr) && r->allFinite();
}

// A frozen factor at the current estimate: raw residual, cost ½ρ(‖r‖²), and the scale that
// turns its cached corrected Jacobian into the current gradient: ρ'(‖r‖²) Jᵀr = scale · J̃ᵀr
// with J̃ = √ρ'_freeze J (exact for losses without curvature correction, such as Huber).
bool IncrementalWindowSolver::Impl::FrozenResidual(const Frozen& fr, const WindowFactor& f,
                                                   Eigen::VectorXd* r, double* cost,
                                                   double* scale) {
  if (!RawResidual(f, r)) return false;
  const double sq = r->squaredNorm();
  if (f.loss == nullptr) {
    *cost = 0.5 * sq;
    *scale = 1.0;
  } else {
    double rho[3];
    f.loss->Evaluate(sq, rho);
    *cost = 0.5 * rho[0];
    const double w = fr.weight;
    *scale = w > 0.0 ? rho[1] / w : 0.0;
  }
  return std::isfinite(*cost);
}

// Lays out the trailing system (units of the unfrozen nodes in time order, then other variable
// blocks) and the combined vector [frozen | trailing], and analyzes the trailing structure when
// the cached analysis does not contain it. False when a factor reaches a block the layout cannot
// place.
bool IncrementalWindowSolver::Impl::LayOut(const WindowProblem& window,
                                           const std::vector<std::vector<double*>>& nodes,
                                           bool fill_reducing, GaussNewtonSummary* summary) {
  const std::vector<BlockSlot>& slots = window.slots();
  if (frozen_slot.size() < slots.size()) frozen_slot.resize(slots.size(), 0);
  LayOutFrozen(slots);
  LayOutTrailing(window, nodes);
  if (!CollectRefs(window)) return false;
  boundary_pos.clear();
  for (const UnitKey& u : boundary) {
    const int t =
        TrailingUnit(u.slot, slots[static_cast<size_t>(u.slot)].spec.tangent_size, u.offset);
    if (t < 0) return false;
    boundary_pos.push_back(t);  // base index for now
  }
  if (t_units.empty()) return false;  // the caller keeps a tail
  AnalyzeTrailing(fill_reducing, summary);
  return ResolveIndices(slots);
}

// The records' own units in elimination order: the frozen part of the combined vector.
void IncrementalWindowSolver::Impl::LayOutFrozen(const std::vector<BlockSlot>& slots) {
  // Frozen coordinates: the records' own units, in elimination order (a block's units are
  // contiguous).
  f_first.assign(slots.size(), -1);
  own_index.clear();
  var_blocks.clear();
  int nf = 0;
  for (const Record& rec : records) {
    own_index.push_back(nf);
    for (size_t u = 0; u < rec.own.size(); ++u) {
      const UnitKey& key = rec.own[u];
      if (u == 0 || key.block != rec.own[u - 1].block) {
        var_blocks.emplace_back();
        var_blocks.back().slot = key.slot;
        f_first[static_cast<size_t>(key.slot)] = nf - key.offset;
      }
      var_blocks.back().Add(key.offset, nf, rec.own_size[u]);
      nf += rec.own_size[u];
    }
  }
  n_frozen_coords = nf;
}

// The trailing units of the unfrozen nodes' blocks that have factors, in time order. The
// other variable blocks follow in factor order (CollectRefs).
void IncrementalWindowSolver::Impl::LayOutTrailing(const WindowProblem& window,
                                                   const std::vector<std::vector<double*>>& nodes) {
  const std::vector<BlockSlot>& slots = window.slots();
  t_units.clear();
  t_sizes.clear();
  t_first_unit.assign(slots.size(), -1);
  t_block_of_unit.clear();
  for (size_t i = records.size(); i < nodes.size(); ++i) {
    for (double* b : nodes[i]) {
      if (window.NumFactorsOf(b) > 0) AddTrailingBlock(slots, window.SlotOf(b));
    }
  }
}

// Appends the units of a variable block that is neither frozen nor laid out yet.
void IncrementalWindowSolver::Impl::AddTrailingBlock(const std::vector<BlockSlot>& slots,
                                                     int slot) {
  const BlockSlot& bs = slots[static_cast<size_t>(slot)];
  if (bs.constant || t_first_unit[static_cast<size_t>(slot)] >= 0 || IsFrozen(slot)) return;
  var_blocks.emplace_back();
  var_blocks.back().slot = slot;
  t_first_unit[static_cast<size_t>(slot)] = static_cast<int>(t_units.size());
  ForEachUnit(bs.spec.tangent_size, 0xffffffffu, [&](int off, int size) {
    t_units.push_back({bs.block, off, slot});
    t_sizes.push_back(size);
    t_block_of_unit.push_back(static_cast<int>(var_blocks.size()) - 1);
  });
}

// The used units of every factor, laying out the variable blocks no node holds on the way;
// false when a factor has no place in the layout.
bool IncrementalWindowSolver::Impl::CollectRefs(const WindowProblem& window) {
  const std::vector<BlockSlot>& slots = window.slots();
  // Used units of every factor: live ones by trailing base index, frozen ones by combined
  // index (trailing units as −1 − base until the positions are known).
  live.clear();
  live_refs.clear();
  live_begin.clear();
  frozen_factors.clear();
  frozen_lin.clear();
  frozen_refs.clear();
  frozen_begin.clear();
  auto it = frozen.begin();  // both maps are ordered by id
  for (const auto& [id, f] : window.factors()) {
    for (int slot : f.block_slots) AddTrailingBlock(slots, slot);
    while (it != frozen.end() && it->first < id) ++it;
    const bool is_frozen = it != frozen.end() && it->first == id;
    std::vector<Ref>& refs = is_frozen ? frozen_refs : live_refs;
    (is_frozen ? frozen_begin : live_begin).push_back(refs.size());
    if (is_frozen) {
      frozen_factors.push_back(&f);
      frozen_lin.push_back(&it->second);
    } else {
      live.push_back(&f);
    }
    bool ok = true;
    for (size_t k = 0; k < f.blocks.size() && ok; ++k) {
      const int slot = f.block_slots[k];
      const BlockSlot& bs = slots[static_cast<size_t>(slot)];
      if (bs.constant) continue;
      const int n = bs.spec.tangent_size;
      ForEachUnit(n, f.used_tangent_masks[k], [&](int off, int size) {
        const int t = TrailingUnit(slot, n, off);
        int index = 0;
        if (t >= 0) {
          index = is_frozen ? -1 - t : t;
        } else {
          index = is_frozen ? FrozenCoordinate(slot, off) : -1;
          if (index < 0) {
            ok = false;
            return;
          }
        }
        refs.push_back({static_cast<int>(k), off, size, index});
      });
    }
    if (!ok) return false;
  }
  live_begin.push_back(live_refs.size());
  frozen_begin.push_back(frozen_refs.size());
  return true;
}

// Analyzes the trailing structure unless the cached analysis contains it.
void IncrementalWindowSolver::Impl::AnalyzeTrailing(bool fill_reducing,
                                                    GaussNewtonSummary* summary) {
  // Analysis: reuse when the sizes match and every pair is stored.
  const int nu = static_cast<int>(t_units.size());
  bool contained = sys.analyzed() && sys.sizes() == t_sizes;
  auto for_each_pair = [&](auto&& visit) {
    for (size_t fi = 0; fi + 1 < live_begin.size(); ++fi) {
      for (size_t a = live_begin[fi]; a < live_begin[fi + 1]; ++a) {
        for (size_t c = a + 1; c < live_begin[fi + 1]; ++c) {
          if (!visit(live_refs[a].index, live_refs[c].index)) return;
        }
      }
    }
    for (size_t a = 0; a < boundary_pos.size(); ++a) {
      for (size_t c = a + 1; c < boundary_pos.size(); ++c) {
        if (!visit(boundary_pos[a], boundary_pos[c])) return;
      }
    }
  };
  if (contained) {
    for_each_pair([&](int a, int c) {
      if (a != c && !sys.HasPair(sys.Position(a), sys.Position(c))) contained = false;
      return contained;
    });
  }
  if (!contained) {
    std::vector<int64_t> wanted;
    for_each_pair([&](int a, int c) {
      if (a != c) {
        wanted.push_back(static_cast<int64_t>(std::min(a, c)) * nu + std::max(a, c));
      }
      return true;
    });
    std::sort(wanted.begin(), wanted.end());
    wanted.erase(std::unique(wanted.begin(), wanted.end()), wanted.end());
    const auto t_analyze = Clock::now();
    sys.AnalyzeMerged(t_sizes, std::move(wanted), fill_reducing);
    summary->reanalyzed = true;
    summary->analyze_s += Seconds(t_analyze, Clock::now());
  }
}

// Elimination positions and combined indices of the refs, the boundary, the var blocks and
// the records' rest; false when a rest unit has no place.
bool IncrementalWindowSolver::Impl::ResolveIndices(const std::vector<BlockSlot>& slots) {
  const int nf = n_frozen_coords;
  const int nu = static_cast<int>(t_units.size());
  // Positions and combined indices.
  for (Ref& r : live_refs) r.index = sys.Position(r.index);
  for (Ref& r : frozen_refs) {
    if (r.index < 0) r.index = nf + sys.ColStart(sys.Position(-1 - r.index));
  }
  for (int& p : boundary_pos) p = sys.Position(p);
  for (int u = 0; u < nu; ++u) {
    VarBlock& vb = var_blocks[static_cast<size_t>(t_block_of_unit[static_cast<size_t>(u)])];
    vb.Add(t_units[static_cast<size_t>(u)].offset, nf + sys.ColStart(sys.Position(u)),
           t_sizes[static_cast<size_t>(u)]);
  }
  rest_index.clear();
  rest_begin.assign(1, 0);
  for (size_t r = 0; r < records.size(); ++r) {
    const Record& rec = records[r];
    for (size_t u = 0; u < rec.rest.size(); ++u) {
      const UnitKey& key = rec.rest[u];
      int first = FrozenCoordinate(key.slot, key.offset);
      if (first < 0) {
        const int t = TrailingUnit(key.slot, slots[static_cast<size_t>(key.slot)].spec.tangent_size,
                                   key.offset);
        if (t < 0) return false;
        first = nf + sys.ColStart(sys.Position(t));
      }
      for (int c = 0; c < rec.rest_size[u]; ++c) rest_index.push_back(first + c);
    }
    rest_begin.push_back(rest_index.size());
  }
  return true;
}

// Linearizes the live factors into the trailing system, adds the frozen part's update D, and
// the gradient of every factor (frozen ones through their cached Jacobians) into g.
bool IncrementalWindowSolver::Impl::Assemble(const WindowProblem& window, double* cost,
                                             std::string* message) {
  const int nf = n_frozen_coords;
  sys.SetZero();
  g.setZero(nf + sys.dimension());
  double c = 0.0;
  for (size_t i = 0; i < live.size(); ++i) {
    const WindowFactor& f = *live[i];
    if (!window.Linearize(f, &lin)) {
      *message = "factor '" + f.type + "' failed to evaluate or is not finite";
      return false;
    }
    c += lin.cost;
    const int nr = lin.num_residuals();
    const auto r = lin.r();
    for (size_t a = live_begin[i]; a < live_begin[i + 1]; ++a) {
      const Ref& ua = live_refs[a];
      AddTransposedProduct(lin.data(static_cast<size_t>(ua.block)),
                           lin.cols(static_cast<size_t>(ua.block)), nr, ua.column, ua.size,
                           r.data(), 1.0, g.data() + nf + sys.ColStart(ua.index));
      for (size_t b = live_begin[i]; b < live_begin[i + 1]; ++b) {
        const Ref& ub = live_refs[b];
        if (ub.index < ua.index) continue;  // upper triangle
        sys.AddProduct(ua.index, ub.index, lin.data(static_cast<size_t>(ua.block)) + ua.column,
                       lin.cols(static_cast<size_t>(ua.block)),
                       lin.data(static_cast<size_t>(ub.block)) + ub.column,
                       lin.cols(static_cast<size_t>(ub.block)), nr);
      }
    }
  }
  if (!boundary_pos.empty()) sys.AddDense(D, boundary_pos);
  Eigen::VectorXd r;
  for (size_t i = 0; i < frozen_factors.size(); ++i) {
    const WindowFactor& f = *frozen_factors[i];
    const Frozen& fr = *frozen_lin[i];
    double fc = 0.0, scale = 1.0;
    if (!FrozenResidual(fr, f, &r, &fc, &scale)) {
      *message = "factor '" + f.type + "' failed to evaluate or is not finite";
      return false;
    }
    c += fc;
    for (size_t a = frozen_begin[i]; a < frozen_begin[i + 1]; ++a) {
      const Ref& u = frozen_refs[a];
      const RowMatrix& J = fr.J[static_cast<size_t>(u.block)];
      AddTransposedProduct(J.data(), static_cast<int>(J.cols()), static_cast<int>(J.rows()),
                           u.column, u.size, r.data(), scale, g.data() + u.index);
    }
  }
  *cost = c;
  return true;
}

// δ = −H⁻¹ g with H = L Lᵀ: forward substitution through the frozen columns, the trailing
// system, back substitution. The trailing factorization must have succeeded.
void IncrementalWindowSolver::Impl::SolveLinear() {
  const int nf = n_frozen_coords;
  delta = -g;
  Eigen::VectorXd tmp;
  for (size_t k = 0; k < records.size(); ++k) {
    const Record& rec = records[k];
    if (rec.own_dim == 0) continue;
    auto y = delta.segment(own_index[k], rec.own_dim);
    rec.Ltt.triangularView<Eigen::Lower>().solveInPlace(y);
    tmp.noalias() = rec.Lrt * y;
    const int* idx = rest_index.data() + rest_begin[k];
    for (Eigen::Index i = 0; i < tmp.size(); ++i) delta[idx[i]] -= tmp[i];
  }
  const Eigen::VectorXd b_t = delta.tail(delta.size() - nf);
  Eigen::VectorXd x_t;
  sys.Solve(b_t, &x_t);
  delta.tail(delta.size() - nf) = x_t;
  for (size_t k = records.size(); k-- > 0;) {
    const Record& rec = records[k];
    if (rec.own_dim == 0) continue;
    const int* idx = rest_index.data() + rest_begin[k];
    tmp.resize(static_cast<Eigen::Index>(rest_begin[k + 1] - rest_begin[k]));
    for (Eigen::Index i = 0; i < tmp.size(); ++i) tmp[i] = delta[idx[i]];
    auto y = delta.segment(own_index[k], rec.own_dim);
    y.noalias() -= rec.Lrt.transpose() * tmp;
    rec.Ltt.transpose().triangularView<Eigen::Upper>().solveInPlace(y);
  }
}

// Saves the variable blocks and moves them by `delta`; false when a block's Plus fails.
bool IncrementalWindowSolver::Impl::ApplyStep(const WindowProblem& window) {
  const std::vector<BlockSlot>& slots = window.slots();
  backup.clear();
  bool ok = true;
  for (const VarBlock& vb : var_blocks) {
    const BlockSlot& bs = slots[static_cast<size_t>(vb.slot)];
    backup.insert(backup.end(), bs.block, bs.block + bs.spec.ambient_size);
    if (!ok) continue;
    double d[32] = {0.0};
    for (size_t u = 0; u < static_cast<size_t>(vb.num_units); ++u) {
      const double* src = delta.data() + vb.units[u].second;
      std::copy(src, src + vb.unit_sizes[u], d + vb.units[u].first);
    }
    double x_new[32];
    ok = bs.spec.Plus(bs.block, d, x_new);
    if (ok) std::copy(x_new, x_new + bs.spec.ambient_size, bs.block);
  }
  return ok;
}

void IncrementalWindowSolver::Impl::RestoreBlocks(const WindowProblem& window) {
  const std::vector<BlockSlot>& slots = window.slots();
  size_t k = 0;
  for (const VarBlock& vb : var_blocks) {
    const BlockSlot& bs = slots[static_cast<size_t>(vb.slot)];
    std::copy(backup.begin() + static_cast<std::ptrdiff_t>(k),
              backup.begin() + static_cast<std::ptrdiff_t>(k + bs.spec.ambient_size), bs.block);
    k += static_cast<size_t>(bs.spec.ambient_size);
  }
}

IncrementalWindowSolver::IncrementalWindowSolver(const IncrementalSolverOptions& options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  impl_->options = options_;
  impl_->sys.SetSupernodal(options_.gauss_newton.factorization ==
                           GaussNewtonOptions::Factorization::kSupernodal);
}

IncrementalWindowSolver::~IncrementalWindowSolver() = default;

int IncrementalWindowSolver::frozen_nodes() const {
  return static_cast<int>(impl_->records.size());
}
int64_t IncrementalWindowSolver::rebuilds() const { return impl_->rebuilds; }
int64_t IncrementalWindowSolver::analyses() const { return impl_->sys.analyses(); }

void IncrementalWindowSolver::Invalidate(const std::string& why) {
  Impl& s = *impl_;
  if (s.records.empty()) return;  // nothing cached: nothing to rebuild
  ++s.rebuilds;
  s.pending_reason = why;
  s.Clear();
}

int IncrementalWindowSolver::CanAbsorbMarginalization(const WindowProblem& window,
                                                      const std::vector<double*>& leaving,
                                                      std::string* why) const {
  std::string reason;
  if (impl_->records.empty()) {
    reason = "nothing frozen";
  } else {
    // The prior must come from linearizations within the threshold of the current estimate.
    for (double* b : leaving) {
      if (!window.HasBlock(b)) continue;
      for (FactorId id : window.FactorsOf(b)) {
        const auto it = impl_->frozen.find(id);
        if (it == impl_->frozen.end()) {
          reason = "a factor on the leaving blocks is not frozen";
        } else {
          reason = impl_->Moved(window, it->second);
        }
        if (!reason.empty()) break;
      }
      if (!reason.empty()) break;
    }
  }
  const int k = reason.empty() ? impl_->AbsorbedRecords(window, leaving) : 0;
  if (reason.empty() && k == 0) reason = "the leaving blocks are not the oldest frozen nodes";
  if (why != nullptr) *why = reason;
  return k;
}

bool IncrementalWindowSolver::FrozenLinearization(FactorId id, const WindowFactor& f,
                                                  DenseLinearization* lin) const {
  const auto it = impl_->frozen.find(id);
  if (it == impl_->frozen.end()) return false;
  Eigen::VectorXd r;
  double cost = 0.0, scale = 1.0;
  if (!Impl::FrozenResidual(it->second, f, &r, &cost, &scale)) return false;
  lin->r = scale * r;
  lin->J.resize(f.blocks.size());
  for (size_t k = 0; k < f.blocks.size(); ++k) lin->J[k] = it->second.J[k];
  return true;
}

void IncrementalWindowSolver::AbsorbMarginalization(const WindowProblem& window, int num_nodes,
                                                    const std::vector<FactorId>& removed,
                                                    FactorId prior) {
  Impl& s = *impl_;
  CHECK(num_nodes >= 1 && num_nodes <= static_cast<int>(s.records.size()));
  for (FactorId id : removed) {
    const auto it = s.frozen.find(id);
    if (it == s.frozen.end()) {
      s.Clear();
      return;
    }
    s.RemovePairs(it->second);
    s.frozen.erase(it);
  }
  for (int k = 0; k < num_nodes; ++k) {
    for (int slot : s.records.front().slots) s.SetFrozen(slot, false);
    s.records.pop_front();
  }
  if (prior < 0) return;
  // The prior is the Schur complement the dropped columns left on the rest of the cache, and
  // that update is already held there (in later columns, or in D for unfrozen blocks), so it
  // enters as a frozen factor whatever blocks it reaches.
  if (!s.FreezeFactor(window, prior, window.factor(prior))) s.Clear();
}

// Validates the cache (dropping it when it no longer describes the window), freezes the nodes
// that left the tail and lays out the solve. False when there is nothing to solve (summary
// says whether that is a success).
bool IncrementalWindowSolver::Impl::Prepare(const WindowProblem& window,
                                            const std::vector<std::vector<double*>>& nodes,
                                            int num_freezable, bool fill_reducing,
                                            IncrementalSummary* summary) {
  GaussNewtonSummary& gs = summary->gauss_newton;
  const auto t_start = Clock::now();
  if (!pending_reason.empty()) {
    summary->rebuilt = true;
    summary->rebuild_reason = pending_reason;
    pending_reason.clear();
  }
  // An empty cache always validates.
  const std::string why = Validate(window, nodes, num_freezable);
  if (!why.empty()) {
    summary->rebuilt = true;
    summary->rebuild_reason = why;
    ++rebuilds;
    Clear();
  }
  int newly = 0;
  while (static_cast<int>(records.size()) < num_freezable &&
         (options.max_newly_frozen_per_solve == 0 || newly < options.max_newly_frozen_per_solve)) {
    if (!FreezeNode(window, nodes[records.size()])) {
      // Not positive definite on its own or unexpected structure: solve with nothing frozen.
      Clear();
      summary->rebuild_reason = "freezing failed";
      break;
    }
    ++newly;
  }
  summary->newly_frozen_nodes += newly;
  const auto t_frozen = Clock::now();
  summary->freeze_s += Seconds(t_start, t_frozen);
  if (!LayOut(window, nodes, fill_reducing, &gs)) {
    Clear();
    if (!LayOut(window, nodes, fill_reducing, &gs)) {
      gs.message = "no variable blocks";
      gs.success = t_units.empty() && n_frozen_coords == 0;
      return false;
    }
  }
  summary->frozen_nodes = static_cast<int>(records.size());
  summary->trailing_dimension = sys.dimension();
  gs.dimension = n_frozen_coords + sys.dimension();
  gs.layout_s += Seconds(t_frozen, Clock::now());
  return true;
}

bool IncrementalWindowSolver::Solve(WindowProblem& window,
                                    const std::vector<std::vector<double*>>& nodes,
                                    int num_freezable, IncrementalSummary* summary) {
  CHECK(summary != nullptr);
  *summary = IncrementalSummary();
  Impl& s = *impl_;
  GaussNewtonSummary& gs = summary->gauss_newton;
  const GaussNewtonOptions& gn = options_.gauss_newton;
  const auto t_start = Clock::now();
  if (options_.relinearize_threshold <= 0.0 || options_.relinearize_threshold_euclidean <= 0.0) {
    num_freezable = 0;
  }
  num_freezable = std::clamp(num_freezable, 0, static_cast<int>(nodes.size()));

  if (!s.Prepare(window, nodes, num_freezable, gn.fill_reducing_ordering, summary)) {
    return gs.success;
  }
  double cost = 0.0;
  bool have_linearization = false;
  for (int iter = 0; iter < gn.max_iterations; ++iter) {
    if (iter > 0 && gn.max_time_s > 0 && Seconds(t_start, Clock::now()) > gn.max_time_s) break;
    // A step that moved frozen nodes beyond the threshold relinearizes them before the next.
    if (iter > 0 && !s.Moved(window).empty() &&
        !s.Prepare(window, nodes, num_freezable, gn.fill_reducing_ordering, summary)) {
      break;
    }
    // Linearize and assemble.
    const auto t_lin = Clock::now();
    if (!s.Assemble(window, &cost, &gs.message)) {
      gs.success = iter > 0;
      if (!gs.success) s.Clear();
      return gs.success;
    }
    if (!have_linearization) gs.initial_cost = cost;
    have_linearization = true;
    const auto t_fact = Clock::now();
    gs.linearize_s += Seconds(t_lin, t_fact);

    // Solve H δ = −g.
    if (!s.sys.Factorize()) {
      gs.message = "window Hessian is not positive definite";
      gs.success = iter > 0;
      gs.final_cost = cost;
      s.Clear();
      return gs.success;
    }
    s.SolveLinear();
    gs.factorize_s += Seconds(t_fact, Clock::now());
    gs.factor_nonzeros = s.sys.FactorNonzeros();
    const double model_decrease = -0.5 * s.g.dot(s.delta);
    ++gs.iterations;
    if (!s.delta.allFinite()) {
      gs.message = "non-finite Gauss-Newton step";
      gs.success = iter > 0;
      gs.final_cost = cost;
      s.Clear();
      return gs.success;
    }
    if (!(model_decrease > 0.0)) {
      gs.message = "converged: the linear model predicts no decrease";
      break;
    }

    // Apply the step, evaluate, accept or restore.
    const auto t_step = Clock::now();
    bool ok = s.ApplyStep(window);
    double new_cost = 0.0;
    ok = ok && window.TotalCost(&new_cost);
    const double ratio = ok ? (cost - new_cost) / model_decrease : -1.0;
    gs.step_s += Seconds(t_step, Clock::now());
    if (!(ratio >= gn.min_relative_decrease)) {
      s.RestoreBlocks(window);
      gs.message = "step rejected (actual / predicted decrease " + std::to_string(ratio) + ")";
      break;
    }
    ++gs.accepted_steps;
    const double decrease = cost - new_cost;
    cost = new_cost;
    if (decrease <= gn.function_tolerance * std::max(cost + decrease, 0.0)) {
      gs.message = "converged: function tolerance";
      break;
    }
  }
  gs.final_cost = cost;
  gs.success = true;
  if (gs.message.empty()) gs.message = "iteration limit";
  return true;
}

}  // namespace vikd
