// Theorem 1 along a run (clik_pin/study/theorem1.py, run_bound): the quantities of its gain bound,
// eqs. (16)-(17), and the exact derivative of the fixed-point map at each θ[k+1] (eqs. 20, 26).
#pragma once

#include "clik_core/law.hpp"

#include <Eigen/Eigenvalues>

namespace clik {

// The induced ∞-norm, the largest absolute row sum; NaN if any entry is NaN (theorem1.inf_norm).
inline double inf_norm(const Matrix& matrix) {
  double largest = 0.0;
  for (Eigen::Index r = 0; r < matrix.rows(); ++r) {
    const double sum = matrix.row(r).cwiseAbs().sum();
    if (std::isnan(sum)) return NaN;
    if (sum > largest) largest = sum;
  }
  return largest;
}

// η, ν, ‖Δθ[k+1]‖∞ and ρ, ‖·‖∞ of eq. (26)'s D along the configurations q (K+1, nq) of a run
// of `law` (its path set); a singular J makes η or ‖Δθ‖ infinite, as in the Python reference.
inline RunBound run_bound(ClikLaw& law, const RowMatrix& q) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const Eigen::Index steps = q.rows() - 1;
  RunBound out;
  out.radius = Vector::Constant(steps, inf);
  out.norm = Vector::Constant(steps, inf);
  Kinematics kinematics;
  for (Eigen::Index k = 0; k <= steps; ++k) {
    law.evaluate(q.row(k).transpose(), kinematics);
    const std::vector<Matrix> derivatives = law.jacobian_derivatives(kinematics);  // [i] = ∂J/∂θ_i
    double largest = derivatives.empty() ? 0.0 : inf_norm(derivatives.front());  // as Python's max(): NaN first stays
    for (std::size_t i = 1; i < derivatives.size(); ++i) {
      const double value = inf_norm(derivatives[i]);
      if (value > largest) largest = value;
    }
    if (largest > out.nu) out.nu = largest;  // eq. (16)
    Matrix pseudo_inverse;
    try {
      pseudo_inverse = law.inverse_matrix(kinematics.jacobian);
    } catch (const SingularJacobian&) {
      out.eta = inf;
      continue;
    }
    const double eta = inf_norm(pseudo_inverse);
    if (eta > out.eta) out.eta = eta;
    if (k == 0) continue;
    const int step = static_cast<int>(k);
    Vector dtheta;
    try {
      dtheta = law.velocity(kinematics, step);  // Δθ[k] as the implicit difference of step k−1
    } catch (const SingularJacobian&) {
      out.dtheta_next = inf;
      continue;
    }
    const double speed = max_abs(dtheta);
    if (speed > out.dtheta_next) out.dtheta_next = speed;
    Matrix derivative;
    try {  // eq. (26)
      derivative = law.velocity_jacobian(kinematics, dtheta, step, true, &derivatives);
    } catch (const InvalidArgument&) {  // no exact derivative for this inverse or task: not measured
      out.radius[k - 1] = out.norm[k - 1] = NaN;
      continue;
    } catch (const SingularJacobian&) {
      continue;
    }
    out.radius[k - 1] = Eigen::EigenSolver<Matrix>(derivative, false).eigenvalues().cwiseAbs().maxCoeff();
    out.norm[k - 1] = inf_norm(derivative);
  }
  return out;
}

}  // namespace clik
