// Generalized inverses Δθ = J#·t of eq. (9), applied without forming J# (clik_pin/inverse.py).
#pragma once

#include "clik_core/common.hpp"
#include "clik_core/external.hpp"

#include <memory>
#include <utility>

#include <Eigen/QR>
#include <Eigen/SVD>

namespace clik {

// Below this Hadamard ratio J counts as singular; below REFINE_BELOW the ratio is recomputed from
// a QR factorization (J·Jᵀ squares κ(J)), as in clik_pin.inverse.
constexpr double SINGULARITY_THRESHOLD = 1e-10;
constexpr double REFINE_BELOW = 1e-4;
// A stack's J has more rows than one task's 6, and its Hadamard ratio falls with the row count
// even where J is well conditioned; there the LU of J·Jᵀ is refined only when its reciprocal
// condition number falls below REFINE_RCOND (clik_pin.inverse.REFINE_RCOND, MAX_TASK_ROWS).
constexpr int MAX_TASK_ROWS = 6;
constexpr double REFINE_RCOND = 1e-8;
constexpr double EPS = std::numeric_limits<double>::epsilon();
// A level's singular values below this fraction of its largest leave the null space to the levels
// below (clik_pin.inverse.PROJECTOR_RANK_TOLERANCE).
constexpr double PROJECTOR_RANK_TOLERANCE = 1e-10;

using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;  // on the stack
using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;

// LU solve that reports an exactly singular matrix as numpy does (LinAlgError -> singular).
inline Vector lu_solve(const Matrix& a, const Vector& b) {
  Eigen::PartialPivLU<Matrix> lu(a);
  const auto& diagonal = lu.matrixLU().diagonal();
  for (Eigen::Index i = 0; i < diagonal.size(); ++i)
    if (diagonal[i] == 0.0) throw SingularJacobian(-1, 0.0);
  return lu.solve(b);
}

enum class InverseKind { minimum_norm, damped, singularity_robust, external };
enum class ObjectiveKind { none, posture, joint_centering, external };

struct Inverse {
  InverseKind kind = InverseKind::minimum_norm;
  double threshold = SINGULARITY_THRESHOLD;  // minimum-norm: measure threshold; singularity-robust: ε
  double damping = 0.0;                      // damped: λ; singularity-robust: λ_max
  // TaskPriority: Δθ = J#t + (I − J#J) z(θ), z = gain·(θ_ref ⊖ θ) on the `bounded` coordinates
  ObjectiveKind objective = ObjectiveKind::none;
  double gain = 0.0;
  Vector q_ref;
  std::vector<bool> bounded;  // joint centring: coordinates pulled to q_ref (posture: all)
  std::shared_ptr<ExternalInverse> external;  // the user's inverse (InverseKind::external)
  std::shared_ptr<ExternalObjective> external_objective;  // the user's objective (ObjectiveKind::external)
  // A task stack's combination (clik_pin.inverse.StackInverse): row r of J and t scaled by
  // row_scale[r] = √w_r (in one level, the weighted least-squares step), and strict priorities over
  // levels of level_sizes rows each, highest first (Siciliano–Slotine): level 1 by this inverse,
  // each lower one in the null space of those above, singularity-robust with (level_threshold,
  // level_damping).
  Vector row_scale;                       // (dim,); empty: all weights 1
  std::vector<Eigen::Index> level_sizes;  // empty or one entry: one level
  double level_threshold = 0.05, level_damping = 0.05;

  bool prioritized() const { return level_sizes.size() > 1; }

  // Δθ = J#·t (GeneralizedInverse.apply; StackInverse.apply for a weighted or prioritised stack).
  Vector apply(const Matrix& jacobian, const Vector& task_vector) const;

  // (J#·t₁, J#·t₂) with one factorization where that is the same arithmetic: the minimum-norm
  // inverse of a wide J of more than 3 rows away from singularities (one LU of J·Jᵀ, two right-hand
  // sides), weighted or not; apply() twice otherwise. The saturation needs both for one J_F.
  std::pair<Vector, Vector> apply_pair(const Matrix& jacobian, const Vector& first, const Vector& second) const;

  // Δθ₁ = J₁#t₁, Δθ_l = Δθ_{l−1} + (J_l P_{l−1})#(t_l − J_l Δθ_{l−1}), P_l = P_{l−1} − (J_l P_{l−1})⁺(J_l P_{l−1}),
  // rows scaled by √w (StackInverse._apply_levels).
  Vector apply_levels(const Matrix& jacobian, const Vector& task_vector) const;

  // ∂Δθ/∂θ_i of apply_levels along each direction i, (n, d), its first level minimum-norm: the
  // recursion B_l = A_l P_{l−1}, ρ_l = b_l − A_l v_{l−1}, G_l = B_lB_lᵀ + λ_l²I, v_l = v_{l−1} + B_lᵀG_l⁻¹ρ_l,
  // P_l = P_{l−1} − B_l⁺B_l (A = S·J, b = S·r) differentiated line by line (eq. 26 through the levels;
  // clik_pin.stack_derivative, docs/stacks.md): ∂v_l = ∂v_{l−1} + ∂B_lᵀw + B_lᵀG_l⁻¹(∂ρ_l − ∂B_lB_lᵀw
  // − B_l∂B_lᵀw − ∂(λ_l²)w), ∂P_l = ∂P_{l−1} − (N_l∂B_lᵀB_l⁺ᵀ + B_l⁺∂B_lN_l). d_jacobian[i] = ∂_iJ,
  // (m, n); d_task.col(i) = ∂_i r, (m,).
  Matrix levels_derivative(const Matrix& jacobian, const Vector& task_vector, const std::vector<Matrix>& d_jacobian,
                           const Matrix& d_task) const;

  // λ² of a lower level (singularity_robust_solve's) and ∂(λ²) = −2λ_max²σ_min·∂σ_min/ε² per
  // direction, ∂σ_min = u_minᵀ∂B v_min, where the damping is active and σ_min > 0; `svd` is the
  // level block's.
  void level_damping_derivative(const Eigen::JacobiSVD<Matrix>& svd, const Matrix& block,
                                const std::vector<Matrix>& d_block, double& lam2, Vector& d_lam2) const;

  // The inverse of one level (GeneralizedInverse.apply of the primary inverse).
  Vector apply_primary(const Matrix& jacobian, const Vector& task_vector) const;

  // Δθ at configuration q: adds the null-space objective of TaskPriority (apply_at).
  Vector apply_at(const Model& model, const Matrix& jacobian, const Vector& task_vector, const Vector& q) const;

  // Whether the minimum-norm solve goes through the QR of Jᵀ instead of the LU of J·Jᵀ (`lu`, null
  // for up to 3 rows): below REFINE_BELOW, unless a stack's J·Jᵀ is well conditioned (REFINE_RCOND).
  static bool refines(Eigen::Index rows, double measure, const Eigen::PartialPivLU<Matrix>* lu) {
    return measure < REFINE_BELOW && !(rows > MAX_TASK_ROWS && lu != nullptr && lu->rcond() >= REFINE_RCOND);
  }

  // Exact solve (square J) or minimum-norm Jᵀ(JJᵀ)⁻¹t (wide J); QR near singularities (MinimumNorm).
  Vector minimum_norm(const Matrix& jacobian, const Vector& task_vector) const;

  template <typename Gram>
  Vector minimum_norm_solve(const Matrix& jacobian, const Vector& task_vector, double measure, const Gram& gram,
                            const Eigen::PartialPivLU<Matrix>* lu) const;

  // Jᵀ(JJᵀ + λ²I)⁻¹t; least squares when λ = 0 (DampedLeastSquares).
  Vector damped(const Matrix& jacobian, const Vector& task_vector) const;

  // Σ σᵢ/(σᵢ² + λ²)·vᵢuᵢᵀt with λ² = λ_max²(1 − (σ_min/ε)²) below ε (SingularityRobust).
  Vector singularity_robust(const Matrix& jacobian, const Vector& task_vector) const;

  static Vector singularity_robust_solve(const Matrix& jacobian, const Vector& task_vector, double threshold,
                                         double damping);
};

}  // namespace clik
