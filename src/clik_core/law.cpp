// The law's derivatives and J# as a matrix (law.hpp), compiled once.
#include "clik_core/law.hpp"

namespace clik {

Matrix ClikLaw::inverse_matrix(const Matrix& jacobian) const {
  const Eigen::Index rows = jacobian.rows();
  Matrix out(jacobian.cols(), rows);
  for (Eigen::Index i = 0; i < rows; ++i) out.col(i) = inverse.apply(jacobian, Vector::Unit(rows, i));
  return out;
}

Matrix ClikLaw::exact_error_jacobian(const Kinematics& kinematics, int k) const {
  if (!inverse.is_minimum_norm())
    throw InvalidArgument("the exact law derivative needs the minimum-norm inverse");
  return task.error_jacobian(x_d.row(k).transpose(), kinematics.x, kinematics.jacobian);
}

Matrix ClikLaw::velocity_jacobian(const Kinematics& kinematics, const Vector& dtheta, int k, bool exact,
                                const std::vector<Matrix>* d_jacobian) {
  const Matrix& jacobian = kinematics.jacobian;
  const Eigen::Index rows = jacobian.rows(), nv = jacobian.cols();
  const bool square = rows == nv;
  std::vector<Matrix> computed;
  if (exact && inverse.prioritized())  // through the levels' recursion, projectors included
    return inverse.levels_derivative(jacobian, Vector(task_vector(kinematics, k)),
                                     jacobian_derivatives(kinematics, d_jacobian, computed),
                                     Matrix(alpha * exact_error_jacobian(kinematics, k)));
  Matrix projector;
  try {
    projector = square ? Matrix(Matrix::Identity(nv, nv)) : Matrix(inverse_matrix(jacobian) * jacobian);
  } catch (const SingularJacobian& error) {
    throw SingularJacobian(k, error.measure);
  }
  if (!exact) return -alpha * projector;  // eq. (23) with E = −J
  const Matrix error_jacobian = exact_error_jacobian(kinematics, k);
  const std::vector<Matrix>& derivatives = jacobian_derivatives(kinematics, d_jacobian, computed);
  Matrix d_jacobian_dtheta(rows, nv);  // column i: (∂_i J) Δθ
  for (Eigen::Index i = 0; i < nv; ++i) d_jacobian_dtheta.col(i) = derivatives[i] * dtheta;
  if (square) return jacobian.partialPivLu().solve(Matrix(alpha * error_jacobian - d_jacobian_dtheta));  // (25)-(26)
  const bool weighted = inverse.row_scale.size() != 0;
  Matrix scaled_jacobian, scaled_rhs = d_jacobian_dtheta - alpha * error_jacobian;
  if (weighted) {
    scaled_jacobian = inverse.row_scale.asDiagonal() * jacobian;
    scaled_rhs = inverse.row_scale.asDiagonal() * scaled_rhs;
  }
  const Matrix& weighted_jacobian = weighted ? scaled_jacobian : jacobian;
  const Matrix gram = weighted_jacobian * weighted_jacobian.transpose();
  const Eigen::PartialPivLU<Matrix> gram_lu(gram);
  Vector w = gram_lu.solve(weighted_jacobian * dtheta);
  if (weighted) w = inverse.row_scale.cwiseProduct(w);  // (S ∂_iJ)ᵀ w = (∂_iJ)ᵀ (S w)
  const Matrix pinv_term = weighted_jacobian.transpose() * gram_lu.solve(scaled_rhs);
  Matrix transposed_w(nv, nv);  // column i: (∂_i J)ᵀ w
  for (Eigen::Index i = 0; i < nv; ++i) transposed_w.col(i) = derivatives[i].transpose() * w;
  const Matrix null_term = (Matrix::Identity(nv, nv) - projector) * transposed_w;
  return null_term - pinv_term;
}

}  // namespace clik
