// Generalized inverses Δθ = J#·t of eq. (9), applied without forming J# (the reference is
// clik_pin/reference/inverse.py; the kinds' parameters are clik_pin/inverse.py).
#pragma once

#include "clik_core/common.hpp"
#include "clik_core/external.hpp"

#include <memory>
#include <utility>

#include <Eigen/QR>
#include <Eigen/SVD>

namespace clik {

// Below this Hadamard ratio J counts as singular; below REFINE_BELOW the ratio is recomputed from
// a QR factorization (J·Jᵀ squares κ(J)), as in clik_pin.reference.inverse.
constexpr double SINGULARITY_THRESHOLD = 1e-10;
constexpr double REFINE_BELOW = 1e-4;
// A stack's J has more rows than one task's 6, and its Hadamard ratio falls with the row count
// even where J is well conditioned; there the LU of J·Jᵀ is refined only when its reciprocal
// condition number falls below REFINE_RCOND (clik_pin.reference.inverse.REFINE_RCOND, MAX_TASK_ROWS).
constexpr int MAX_TASK_ROWS = 6;
constexpr double REFINE_RCOND = 1e-8;
constexpr double EPS = std::numeric_limits<double>::epsilon();
// A level's singular values below this fraction of its largest leave the null space to the levels
// below (clik_pin.reference.inverse.PROJECTOR_RANK_TOLERANCE).
constexpr double PROJECTOR_RANK_TOLERANCE = 1e-10;

using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;  // on the stack
using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;
using TaskGram = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, MAX_TASK_ROWS, MAX_TASK_ROWS>;

// The Gram matrix G = J·Jᵀ (m×m) of J (m, nv), m ≤ Gram's largest size. Up to 3 rows: the lower
// triangle as dot products, mirrored (Eigen's lazy product, which evaluates all m² entries through
// its generic kernel, took 2-3× as long there); more rows: the lazy product (as fast as the loops).
template <typename Gram>
Gram gram_matrix(const Matrix& jacobian) {
  const Eigen::Index m = jacobian.rows(), n = jacobian.cols();
  if (m > 3) return jacobian.lazyProduct(jacobian.transpose());
  Gram gram(m, m);
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j <= i; ++j) {
      double sum = 0.0;
      for (Eigen::Index k = 0; k < n; ++k) sum += jacobian(i, k) * jacobian(j, k);
      gram(i, j) = gram(j, i) = sum;
    }
  return gram;
}

// LU solve that reports an exactly singular matrix as numpy does (LinAlgError -> singular).
inline Vector lu_solve(const Matrix& a, const Vector& b) {
  Eigen::PartialPivLU<Matrix> lu(a);
  const auto& diagonal = lu.matrixLU().diagonal();
  for (Eigen::Index i = 0; i < diagonal.size(); ++i)
    if (diagonal[i] == 0.0) throw SingularJacobian(-1, 0.0);
  return lu.solve(b);
}

// One generalized inverse J# of eq. (9) (clik_pin.inverse.GeneralizedInverse), read-only: one
// subclass per kind below, and UserInverse around a Python one.
class GeneralizedInverse {
 public:
  virtual ~GeneralizedInverse() = default;
  // Δθ = J#·t, (nv,), for J (dim, nv) and t (dim,).
  virtual Vector apply(const Matrix& jacobian, const Vector& task_vector) const = 0;
  // Whether the inverse reads the configuration (a user's apply_at); then apply_at replaces the
  // whole combination of Inverse::apply_at, as clik_pin.inverse does.
  virtual bool reads_configuration() const { return false; }
  virtual Vector apply_at(const Matrix& jacobian, const Vector& task_vector, const Vector& /*q*/) const {
    return apply(jacobian, task_vector);
  }
  // (J#·t₁, J#·t₂): apply() twice, unless one factorization serves both (MinimumNorm).
  virtual std::pair<Vector, Vector> apply_pair(const Matrix& jacobian, const Vector& first,
                                               const Vector& second) const {
    return {apply(jacobian, first), apply(jacobian, second)};
  }
};

// Exact solve (square J) or minimum-norm Jᵀ(JJᵀ)⁻¹t (wide J); QR near singularities; J counts
// as singular below `threshold` of its Hadamard ratio (clik_pin.inverse.MinimumNorm).
class MinimumNorm final : public GeneralizedInverse {
 public:
  explicit MinimumNorm(double threshold_ = SINGULARITY_THRESHOLD) : threshold(threshold_) {}
  Vector apply(const Matrix& jacobian, const Vector& task_vector) const override;
  // One LU of J·Jᵀ and two right-hand sides for a wide J of more than 3 rows away from singularities
  // (the same factorization as two solves); apply() twice otherwise. The saturation needs both for one J_F.
  std::pair<Vector, Vector> apply_pair(const Matrix& jacobian, const Vector& first,
                                       const Vector& second) const override;

  // Whether the solve goes through the QR of Jᵀ instead of the LU of J·Jᵀ (`lu`, null for up to
  // 3 rows): below REFINE_BELOW, unless a stack's J·Jᵀ is well conditioned (REFINE_RCOND).
  template <typename Lu>
  static bool refines(Eigen::Index rows, double measure, const Lu* lu) {
    return measure < REFINE_BELOW && !(rows > MAX_TASK_ROWS && lu != nullptr && lu->rcond() >= REFINE_RCOND);
  }

 private:
  // J·Jᵀ and its LU for up to MAX_TASK_ROWS rows (one task): on the stack, from the coefficient
  // product (Eigen's blocked product and LU cost more than they save at this size); a stack's
  // larger J·Jᵀ on the heap.
  template <typename Gram>
  Vector factor_and_solve(const Matrix& jacobian, const Vector& task_vector) const;
  template <typename Gram>
  std::pair<Vector, Vector> factor_and_solve_pair(const Matrix& jacobian, const Vector& first,
                                                  const Vector& second) const;

  template <typename Gram, typename Lu>
  Vector solve(const Matrix& jacobian, const Vector& task_vector, double measure, const Gram& gram,
               const Lu* lu) const;

  double threshold;
};

// Jᵀ(JJᵀ + λ²I)⁻¹t; least squares when λ = 0 (clik_pin.inverse.DampedLeastSquares).
class DampedLeastSquares final : public GeneralizedInverse {
 public:
  explicit DampedLeastSquares(double damping_) : damping(damping_) {}
  Vector apply(const Matrix& jacobian, const Vector& task_vector) const override;

 private:
  double damping;  // λ
};

// Σ σᵢ/(σᵢ² + λ²)·vᵢuᵢᵀt with λ² = λ_max²(1 − (σ_min/ε)²) below ε (clik_pin.inverse.SingularityRobust).
class SingularityRobust final : public GeneralizedInverse {
 public:
  SingularityRobust(double threshold_, double max_damping_) : threshold(threshold_), max_damping(max_damping_) {}
  Vector apply(const Matrix& jacobian, const Vector& task_vector) const override;

 private:
  double threshold;    // ε
  double max_damping;  // λ_max
};

// The user's inverse (a clik_pin.inverse.GeneralizedInverse subclass, through its trampoline); its
// results' shapes are checked.
class UserInverse final : public GeneralizedInverse {
 public:
  explicit UserInverse(std::shared_ptr<ExternalInverse> external_) : external(std::move(external_)) {}
  Vector apply(const Matrix& jacobian, const Vector& task_vector) const override;
  bool reads_configuration() const override { return external->uses_configuration(); }
  Vector apply_at(const Matrix& jacobian, const Vector& task_vector, const Vector& q) const override;

 private:
  std::shared_ptr<ExternalInverse> external;
};

// The null-space velocity z(θ), (nv,), of task priority (clik_pin.inverse.NullSpaceObjective).
class NullSpaceObjective {
 public:
  virtual ~NullSpaceObjective() = default;
  virtual Vector velocity(const Model& model, const Vector& q) const = 0;
  // Throws InvalidArgument where the objective does not fit `model` (when a solver is built).
  virtual void check(const Model& /*model*/) const {}
};

// z = gain·(θ_ref ⊖ θ) with θ_ref's coordinates where `bounded` marks them and θ's elsewhere:
// clik_pin.inverse.Posture marks them all, its subclass JointCentering the joints with limits.
class Posture final : public NullSpaceObjective {
 public:
  Posture(double gain_, Vector q_ref_, std::vector<bool> bounded_)
      : gain(gain_), q_ref(std::move(q_ref_)), bounded(std::move(bounded_)) {}
  Vector velocity(const Model& model, const Vector& q) const override;
  void check(const Model& model) const override;

 private:
  double gain;
  Vector q_ref;               // (nq,)
  std::vector<bool> bounded;  // (nq,)
};

// The user's objective (a clik_pin.inverse.NullSpaceObjective subclass), its shape checked.
class UserObjective final : public NullSpaceObjective {
 public:
  explicit UserObjective(std::shared_ptr<ExternalObjective> external_) : external(std::move(external_)) {}
  Vector velocity(const Model& model, const Vector& q) const override;

 private:
  std::shared_ptr<ExternalObjective> external;
};

// The inverse a law applies: a GeneralizedInverse `primary`, combined with what a task stack and
// task priority add (clik_pin.inverse.StackInverse, TaskPriority). The kinds are shared and
// read-only, so copies of a solver share them.
struct Inverse {
  std::shared_ptr<const GeneralizedInverse> primary = std::make_shared<MinimumNorm>();
  // TaskPriority: Δθ = J#t + (I − J#J) z(θ); null: none.
  std::shared_ptr<const NullSpaceObjective> objective;
  // A task stack's combination (clik_pin.inverse.StackInverse): row r of J and t scaled by
  // row_scale[r] = √w_r (in one level, the weighted least-squares step), and strict priorities over
  // levels of level_sizes rows each, highest first (Siciliano–Slotine): level 1 by `primary`,
  // each lower one in the null space of those above, singularity-robust with (level_threshold,
  // level_damping).
  Vector row_scale;                       // (dim,); empty: all weights 1
  std::vector<Eigen::Index> level_sizes;  // empty or one entry: one level
  double level_threshold = 0.05, level_damping = 0.05;

  bool prioritized() const { return level_sizes.size() > 1; }
  // Whether the row weights and priority levels, where it has them, are for `rows` rows.
  bool covers_rows(Eigen::Index rows) const {
    Eigen::Index level_rows = 0;
    for (Eigen::Index size : level_sizes) level_rows += size;
    return (row_scale.size() == 0 || row_scale.size() == rows) && (level_rows == 0 || level_rows == rows);
  }
  // The minimum-norm primary inverse without an objective, which an exact law derivative (eq. 26) needs.
  bool is_minimum_norm() const { return objective == nullptr && dynamic_cast<const MinimumNorm*>(primary.get()); }

  // Δθ = J#·t (GeneralizedInverse.apply; StackInverse.apply for a weighted or prioritised stack).
  Vector apply(const Matrix& jacobian, const Vector& task_vector) const;

  // (J#·t₁, J#·t₂), weighted or not, with one factorization where the primary inverse has one.
  std::pair<Vector, Vector> apply_pair(const Matrix& jacobian, const Vector& first, const Vector& second) const;

  // Δθ₁ = J₁#t₁, Δθ_l = Δθ_{l−1} + (J_l P_{l−1})#(t_l − J_l Δθ_{l−1}), P_l = P_{l−1} − (J_l P_{l−1})⁺(J_l P_{l−1}),
  // rows scaled by √w (StackInverse._apply_levels).
  Vector apply_levels(const Matrix& jacobian, const Vector& task_vector) const;

  // ∂Δθ/∂θ_i of apply_levels along each direction i, (n, d), its first level minimum-norm: the
  // recursion B_l = A_l P_{l−1}, ρ_l = b_l − A_l v_{l−1}, G_l = B_lB_lᵀ + λ_l²I, v_l = v_{l−1} + B_lᵀG_l⁻¹ρ_l,
  // P_l = P_{l−1} − B_l⁺B_l (A = S·J, b = S·r) differentiated line by line (eq. 26 through the levels;
  // clik_pin.reference.stack_derivative, docs/stacks.md): ∂v_l = ∂v_{l−1} + ∂B_lᵀw + B_lᵀG_l⁻¹(∂ρ_l − ∂B_lB_lᵀw
  // − B_l∂B_lᵀw − ∂(λ_l²)w), ∂P_l = ∂P_{l−1} − (N_l∂B_lᵀB_l⁺ᵀ + B_l⁺∂B_lN_l). d_jacobian[i] = ∂_iJ,
  // (m, n); d_task.col(i) = ∂_i r, (m,).
  Matrix levels_derivative(const Matrix& jacobian, const Vector& task_vector, const std::vector<Matrix>& d_jacobian,
                           const Matrix& d_task) const;

  // λ² of a lower level (singularity_robust_solve's) and ∂(λ²) = −2λ_max²σ_min·∂σ_min/ε² per
  // direction, ∂σ_min = u_minᵀ∂B v_min, where the damping is active and σ_min > 0; `svd` is the
  // level block's.
  void level_damping_derivative(const Eigen::JacobiSVD<Matrix>& svd, const Matrix& block,
                                const std::vector<Matrix>& d_block, double& lam2, Vector& d_lam2) const;

  // Δθ at configuration q: adds the null-space objective of TaskPriority (apply_at).
  Vector apply_at(const Model& model, const Matrix& jacobian, const Vector& task_vector, const Vector& q) const;
};

// The singularity-robust solve with (ε, λ_max) = (threshold, damping): SingularityRobust's, and a
// lower priority level's.
Vector singularity_robust_solve(const Matrix& jacobian, const Vector& task_vector, double threshold, double damping);

}  // namespace clik
