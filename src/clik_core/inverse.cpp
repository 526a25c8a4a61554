// The generalized inverses of eq. (9) (inverse.hpp), compiled once.
#include "clik_core/inverse.hpp"

namespace clik {

// Hadamard ratio sqrt(det G)/sqrt(∏ G_ii) of the Gram matrix G = J·Jᵀ (inverse._gram_measure): the
// core's own closed form for 1 to 3 rows, any size from the LU factors of G.
template <typename Gram, typename Lu = Eigen::PartialPivLU<Matrix>>
double gram_measure(const Gram& gram, const Lu* lu = nullptr) {
  const Eigen::Index rows = gram.rows();
  double scale, det;
  if (rows == 1) {
    scale = gram(0, 0);
    det = scale;
  } else if (rows == 2) {
    const double a = gram(0, 0), b = gram(0, 1), d = gram(1, 1);
    scale = a * d;
    det = a * d - b * b;
  } else if (rows == 3) {
    const double a = gram(0, 0), b = gram(0, 1), c = gram(0, 2), d = gram(1, 1), e = gram(1, 2), f = gram(2, 2);
    scale = a * d * f;
    det = a * (d * f - e * e) - b * (b * f - c * e) + c * (b * e - c * d);
  } else {
    scale = gram.diagonal().prod();
    if (scale == 0.0) return 0.0;
    det = lu->determinant();
    return std::sqrt(std::max(det, 0.0)) / std::sqrt(scale);
  }
  if (scale == 0.0) return 0.0;
  return std::sqrt(std::max(det, 0.0)) / std::sqrt(scale);
}

// Solve A·x = b for a 1×1 to 3×3 A by the adjugate (the core's closed form of the reference's
// np.linalg.solve); nullopt if det = 0.
template <typename Small>
std::optional<SmallVector> solve_small(const Small& m, const Vector& rhs) {
  const Eigen::Index size = m.rows();
  SmallVector out(size);
  if (size == 1) {
    const double det = m(0, 0);
    if (det == 0.0) return std::nullopt;
    out[0] = rhs[0] / det;
    return out;
  }
  if (size == 2) {
    const double a = m(0, 0), b = m(0, 1), c = m(1, 0), d = m(1, 1), u = rhs[0], v = rhs[1];
    const double det = a * d - b * c;
    if (det == 0.0) return std::nullopt;
    out << (d * u - b * v) / det, (a * v - c * u) / det;
    return out;
  }
  const double a = m(0, 0), b = m(0, 1), c = m(0, 2), d = m(1, 0), e = m(1, 1), f = m(1, 2), g = m(2, 0), h = m(2, 1),
               i = m(2, 2), u = rhs[0], v = rhs[1], w = rhs[2];
  const double c00 = e * i - f * h, c01 = f * g - d * i, c02 = d * h - e * g;
  const double det = a * c00 + b * c01 + c * c02;
  if (det == 0.0) return std::nullopt;
  out << (c00 * u + (c * h - b * i) * v + (b * f - c * e) * w) / det,
      (c01 * u + (a * i - c * g) * v + (c * d - a * f) * w) / det,
      (c02 * u + (b * g - a * h) * v + (a * e - b * d) * w) / det;
  return out;
}
// ------------------------------------------------------------------ the kinds of generalized inverse

Vector MinimumNorm::apply(const Matrix& jacobian, const Vector& task_vector) const {
  const Eigen::Index rows = jacobian.rows(), columns = jacobian.cols();
  if (rows > columns) {
    throw InvalidArgument("the task has " + std::to_string(rows) + " dimensions but the robot only " +
                          std::to_string(columns) +
                          " degrees of freedom; no exact inverse exists: track fewer axes (a task mask) or use a "
                          "damped inverse");
  }
  if (rows <= 3) {  // closed forms, no LU
    const SmallMatrix gram = gram_matrix<SmallMatrix>(jacobian);
    const Eigen::PartialPivLU<Matrix>* no_lu = nullptr;
    return solve(jacobian, task_vector, gram_measure(gram), gram, no_lu);
  }
  if (rows <= MAX_TASK_ROWS) return factor_and_solve<TaskGram>(jacobian, task_vector);
  return factor_and_solve<Matrix>(jacobian, task_vector);
}

template <typename Gram>
Vector MinimumNorm::factor_and_solve(const Matrix& jacobian, const Vector& task_vector) const {
  const Gram gram = gram_matrix<Gram>(jacobian);
  const Eigen::PartialPivLU<Gram> lu(gram);  // one factorization for the measure and the solve
  return solve(jacobian, task_vector, gram_measure(gram, &lu), gram, &lu);
}

std::pair<Vector, Vector> MinimumNorm::apply_pair(const Matrix& jacobian, const Vector& first,
                                                  const Vector& second) const {
  const Eigen::Index rows = jacobian.rows();
  if (rows <= 3 || rows >= jacobian.cols()) return {apply(jacobian, first), apply(jacobian, second)};
  if (rows <= MAX_TASK_ROWS) return factor_and_solve_pair<TaskGram>(jacobian, first, second);
  return factor_and_solve_pair<Matrix>(jacobian, first, second);
}

template <typename Gram>
std::pair<Vector, Vector> MinimumNorm::factor_and_solve_pair(const Matrix& jacobian, const Vector& first,
                                                             const Vector& second) const {
  const Eigen::Index rows = jacobian.rows();
  Matrix rhs(rows, 2);
  rhs.col(0) = first;
  rhs.col(1) = second;
  const Gram gram = gram_matrix<Gram>(jacobian);
  const Eigen::PartialPivLU<Gram> lu(gram);
  const double measure = gram_measure(gram, &lu);
  const bool refine = refines(rows, measure, &lu);
  bool zero_pivot = false;
  for (Eigen::Index i = 0; i < rows; ++i) zero_pivot = zero_pivot || lu.matrixLU()(i, i) == 0.0;
  if (refine || !(measure >= threshold) || zero_pivot)  // the single solves raise or refine
    return {apply(jacobian, first), apply(jacobian, second)};
  const Matrix out = jacobian.transpose() * lu.solve(rhs);
  return {out.col(0), out.col(1)};
}

template <typename Gram, typename Lu>
Vector MinimumNorm::solve(const Matrix& jacobian, const Vector& task_vector, double measure, const Gram& gram,
                          const Lu* lu) const {
  const Eigen::Index rows = jacobian.rows(), columns = jacobian.cols();
  const bool refine = refines(rows, measure, lu);
  if (refine) {
    // J = RᵀQᵀ with Jᵀ = QR: the minimum-norm (or exact) solution is Q·R⁻ᵀt, errors ∝ κ(J)
    const double scale = jacobian.rowwise().norm().prod();
    if (scale == 0.0) {  // a zero row: rank-deficient
      if (!(0.0 >= threshold)) throw SingularJacobian(-1, 0.0);
      if (rows == columns) return lu_solve(jacobian, task_vector);
      throw SingularJacobian(-1, 0.0);
    }
    Eigen::HouseholderQR<Matrix> qr(jacobian.transpose());
    const Matrix triangle = qr.matrixQR().topRows(rows).triangularView<Eigen::Upper>();
    measure = triangle.diagonal().cwiseAbs().prod() / scale;
    if (!(measure >= threshold)) throw SingularJacobian(-1, measure);
    if (rows == columns) return lu_solve(jacobian, task_vector);
    if (measure < EPS) throw SingularJacobian(-1, measure);
    const Matrix orthonormal = qr.householderQ() * Matrix::Identity(columns, rows);
    return orthonormal * lu_solve(triangle.transpose(), task_vector);
  }
  if (!(measure >= threshold)) throw SingularJacobian(-1, measure);
  if (rows <= 3) {
    if (rows == columns) {
      auto solution = solve_small(jacobian, task_vector);
      if (!solution) throw SingularJacobian(-1, 0.0);
      return *solution;
    }
    auto w = solve_small(gram, task_vector);
    if (!w) throw SingularJacobian(-1, 0.0);
    return jacobian.transpose() * *w;
  }
  if (rows == columns) return lu_solve(jacobian, task_vector);
  for (Eigen::Index i = 0; i < rows; ++i)
    if (lu->matrixLU()(i, i) == 0.0) throw SingularJacobian(-1, 0.0);
  return jacobian.transpose() * lu->solve(task_vector);
}

Vector DampedLeastSquares::apply(const Matrix& jacobian, const Vector& task_vector) const {
  if (damping == 0.0) return jacobian.completeOrthogonalDecomposition().solve(task_vector);
  const Matrix gram = jacobian * jacobian.transpose() +
                      damping * damping * Matrix::Identity(jacobian.rows(), jacobian.rows());
  return jacobian.transpose() * lu_solve(gram, task_vector);
}

Vector SingularityRobust::apply(const Matrix& jacobian, const Vector& task_vector) const {
  return singularity_robust_solve(jacobian, task_vector, threshold, max_damping);
}

namespace {

Vector checked_velocity(Vector velocity, Eigen::Index nv, const char* what) {
  if (velocity.size() != nv)
    throw InvalidArgument(std::string(what) + " must return shape (" + std::to_string(nv) + ",), got (" +
                          std::to_string(velocity.size()) + ",)");
  return velocity;
}

}  // namespace

Vector UserInverse::apply(const Matrix& jacobian, const Vector& task_vector) const {
  return checked_velocity(external->apply(jacobian, task_vector), jacobian.cols(), "a user inverse's apply(J, t)");
}

Vector UserInverse::apply_at(const Matrix& jacobian, const Vector& task_vector, const Vector& q) const {
  return checked_velocity(external->apply_at(jacobian, task_vector, q), jacobian.cols(),
                          "a user inverse's apply_at(J, t, q)");
}

Vector Posture::velocity(const Model& model, const Vector& q) const {
  Vector target = q;
  for (Eigen::Index i = 0; i < q.size(); ++i)
    if (bounded[static_cast<std::size_t>(i)]) target[i] = q_ref[i];
  return gain * pinocchio::difference(model, q, target);
}

void Posture::check(const Model& model) const {
  if (q_ref.size() != model.nq || static_cast<Eigen::Index>(bounded.size()) != model.nq)
    throw InvalidArgument("the null-space objective's q_ref must have shape (" + std::to_string(model.nq) + ",)");
}

Vector UserObjective::velocity(const Model& model, const Vector& q) const {
  return checked_velocity(external->velocity(q), model.nv, "a null-space objective's velocity(q)");
}

// ------------------------------------------------------------------ the combination a law applies

Vector Inverse::apply(const Matrix& jacobian, const Vector& task_vector) const {
  if (prioritized()) return apply_levels(jacobian, task_vector);
  if (row_scale.size() != 0)
    return primary->apply(row_scale.asDiagonal() * jacobian, row_scale.cwiseProduct(task_vector));
  return primary->apply(jacobian, task_vector);
}

std::pair<Vector, Vector> Inverse::apply_pair(const Matrix& jacobian, const Vector& first, const Vector& second) const {
  if (prioritized()) return {apply(jacobian, first), apply(jacobian, second)};
  if (row_scale.size() != 0)
    return primary->apply_pair(row_scale.asDiagonal() * jacobian, row_scale.cwiseProduct(first),
                               row_scale.cwiseProduct(second));
  return primary->apply_pair(jacobian, first, second);
}

Vector Inverse::apply_levels(const Matrix& jacobian, const Vector& task_vector) const {
  const Eigen::Index nv = jacobian.cols();
  Vector velocity = Vector::Zero(nv);
  Matrix projector = Matrix::Identity(nv, nv);
  Eigen::Index row = 0;
  for (std::size_t level = 0; level < level_sizes.size(); ++level) {
    const Eigen::Index size = level_sizes[level];
    Matrix block = jacobian.middleRows(row, size);
    Vector wanted = task_vector.segment(row, size);
    if (row_scale.size() != 0) {
      block = row_scale.segment(row, size).asDiagonal() * block;
      wanted = wanted.cwiseProduct(row_scale.segment(row, size));
    }
    row += size;
    if (level == 0) {
      velocity = primary->apply(block, wanted);
    } else {
      const Vector rest = wanted - block * velocity;  // t_l − J_l Δθ_{l−1}, with J_l itself
      block = block * projector;
      velocity += singularity_robust_solve(block, rest, level_threshold, level_damping);
    }
    if (level + 1 < level_sizes.size()) {
      // remove the level's row space from the null space: the first r columns of Q in the
      // rank-revealing QR blockᵀ = QRΠ span it (an SVD's V_r in the reference; same projector)
      Eigen::ColPivHouseholderQR<Matrix> qr(block.transpose());
      qr.setThreshold(PROJECTOR_RANK_TOLERANCE);
      if (qr.rank() == nv) break;  // no null space left: the lower levels get nothing
      const Matrix basis = Matrix(qr.householderQ()).leftCols(qr.rank());
      projector -= basis * basis.transpose();
    }
  }
  return velocity;
}

Matrix Inverse::levels_derivative(const Matrix& jacobian, const Vector& task_vector, const std::vector<Matrix>& d_jacobian,
                                const Matrix& d_task) const {
  const Eigen::Index rows = jacobian.rows(), n = jacobian.cols();
  const Eigen::Index directions = static_cast<Eigen::Index>(d_jacobian.size());
  const Vector scale = row_scale.size() != 0 ? row_scale : Vector(Vector::Ones(rows));
  const Matrix scaled_jacobian = scale.asDiagonal() * jacobian;
  const Vector scaled_task = scale.cwiseProduct(task_vector);
  const Matrix scaled_d_task = scale.asDiagonal() * d_task;
  Vector velocity = Vector::Zero(n);
  Matrix d_velocity = Matrix::Zero(n, directions);
  Matrix projector = Matrix::Identity(n, n);
  std::vector<Matrix> d_projector(static_cast<std::size_t>(directions), Matrix::Zero(n, n));
  std::vector<Matrix> d_a(d_projector.size()), d_block(d_projector.size());
  Eigen::Index start = 0;
  for (std::size_t level = 0; level < level_sizes.size(); ++level) {
    const Eigen::Index size = level_sizes[level];
    const Matrix a = scaled_jacobian.middleRows(start, size);
    const Matrix block = a * projector;
    const Vector rest = scaled_task.segment(start, size) - a * velocity;
    for (Eigen::Index i = 0; i < directions; ++i) {
      const auto d = static_cast<std::size_t>(i);
      d_a[d] = scale.segment(start, size).asDiagonal() * d_jacobian[d].middleRows(start, size);
      d_block[d] = d_a[d] * projector + a * d_projector[d];
    }
    // one SVD per level (with two levels or more each needs it): its damping, its projector
    const Eigen::JacobiSVD<Matrix> svd(block, Eigen::ComputeThinU | Eigen::ComputeThinV);
    double lam2 = 0.0;
    Vector d_lam2 = Vector::Zero(directions);
    if (level > 0) level_damping_derivative(svd, block, d_block, lam2, d_lam2);
    const Matrix gram = block * block.transpose() + lam2 * Matrix::Identity(size, size);
    const Eigen::PartialPivLU<Matrix> lu(gram);
    const Vector w = lu.solve(rest);
    const Vector step = block.transpose() * w;
    Matrix inner(size, directions);
    for (Eigen::Index i = 0; i < directions; ++i) {
      const auto d = static_cast<std::size_t>(i);
      const Vector d_rest = scaled_d_task.col(i).segment(start, size) - d_a[d] * velocity - a * d_velocity.col(i);
      inner.col(i) = d_rest - d_block[d] * step - block * (d_block[d].transpose() * w) - d_lam2[i] * w;
      d_velocity.col(i) += d_block[d].transpose() * w;
    }
    d_velocity += block.transpose() * lu.solve(inner);
    velocity += step;
    start += size;
    if (level + 1 == level_sizes.size()) break;
    const Vector& sigma = svd.singularValues();
    Eigen::Index rank = 0;
    while (rank < sigma.size() && sigma[rank] > PROJECTOR_RANK_TOLERANCE * sigma[0]) ++rank;
    if (rank == n) break;  // no null space left: the lower levels add nothing, nor their derivatives
    const Matrix basis = svd.matrixV().leftCols(rank);
    const Matrix pseudo = basis * sigma.head(rank).cwiseInverse().asDiagonal() *
                          svd.matrixU().leftCols(rank).transpose();  // B⁺, (n, size)
    const Matrix null = Matrix::Identity(n, n) - pseudo * block;
    for (std::size_t d = 0; d < d_projector.size(); ++d)
      d_projector[d] -= null * d_block[d].transpose() * pseudo.transpose() + pseudo * d_block[d] * null;
    projector -= basis * basis.transpose();
  }
  return d_velocity;
}

void Inverse::level_damping_derivative(const Eigen::JacobiSVD<Matrix>& svd, const Matrix& block,
                                     const std::vector<Matrix>& d_block, double& lam2, Vector& d_lam2) const {
  const Vector& sigma = svd.singularValues();
  const bool wide = block.rows() <= block.cols();
  const double smallest = wide ? sigma[sigma.size() - 1] : 0.0;
  const double lam =
      smallest >= level_threshold ? 0.0 : level_damping * std::sqrt(1.0 - std::pow(smallest / level_threshold, 2));
  if (lam == 0.0 && (!wide || smallest == 0.0))
    throw InvalidArgument(
        "Newton's derivative of a rank-deficient priority level needs its damping (level_max_damping > 0)");
  lam2 = lam * lam;
  if (lam == 0.0 || !wide || smallest == 0.0) return;
  const Eigen::Index last = sigma.size() - 1;
  for (std::size_t d = 0; d < d_block.size(); ++d) {
    const double d_smallest = svd.matrixU().col(last).dot(d_block[d] * svd.matrixV().col(last));
    d_lam2[static_cast<Eigen::Index>(d)] =
        -2.0 * level_damping * level_damping * smallest * d_smallest / (level_threshold * level_threshold);
  }
}

Vector Inverse::apply_at(const Model& model, const Matrix& jacobian, const Vector& task_vector, const Vector& q) const {
  if (primary->reads_configuration()) return primary->apply_at(jacobian, task_vector, q);
  if (objective == nullptr) return apply(jacobian, task_vector);
  const Vector z = objective->velocity(model, q);
  return apply(jacobian, task_vector) + z - apply(jacobian, jacobian * z);
}

Vector singularity_robust_solve(const Matrix& jacobian, const Vector& task_vector, double threshold, double damping) {
  Eigen::JacobiSVD<Matrix> svd(jacobian, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Vector& sigma = svd.singularValues();
  const double smallest = jacobian.rows() <= jacobian.cols() ? sigma[sigma.size() - 1] : 0.0;
  const double lam = smallest >= threshold ? 0.0 : damping * std::sqrt(1.0 - std::pow(smallest / threshold, 2));
  Vector gains(sigma.size());
  for (Eigen::Index i = 0; i < sigma.size(); ++i) {
    if (lam > 0.0)
      gains[i] = sigma[i] / (sigma[i] * sigma[i] + lam * lam);
    else
      gains[i] = sigma[i] > 0 ? 1.0 / sigma[i] : 0.0;
  }
  return svd.matrixV() * (gains.array() * (svd.matrixU().transpose() * task_vector).array()).matrix();
}

}  // namespace clik
