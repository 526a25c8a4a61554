// The CLIK law, eqs. (8)-(9): Δθ = J#(θ)·(Δx_d[k] + α·(x_d[k] ⊖ f(θ))) (clik_pin/reference/law.py).
#pragma once

#include "clik_core/inverse.hpp"
#include "clik_core/tasks.hpp"

namespace clik {

// The kinematic quantities at one configuration, evaluated once and reused (law.Kinematics).
struct Kinematics {
  Vector q;         // (nq,)
  Vector x;         // f(q), (value_size,)
  Matrix jacobian;  // J(q), (dim, nv)
};

struct ClikLaw {
  const Model& model;
  Data data;
  Task task;
  Inverse inverse;
  double alpha;
  RowMatrix x_d;   // desired values, (N+1, value_size)
  RowMatrix dx_d;  // desired velocities, (N+1, dim)
  long evaluations = 0;
  long derivative_evaluations = 0;
  Kinematics scratch;            // the pass of a fixed-point iteration, reused
  Vector error_buffer, task_buffer;

  ClikLaw(const Model& model_, Task task_, Inverse inverse_, double alpha_)
      : model(model_), data(model_), task(std::move(task_)), inverse(std::move(inverse_)), alpha(alpha_) {}

  // One kinematics pass at q: f(q) and J(q), into `out` (its buffers reused).
  void evaluate(const Vector& q, Kinematics& out) {
    ++evaluations;
    out.q = q;
    task.kinematics(model, data, q, out.x, out.jacobian);
  }

  Kinematics evaluate(const Vector& q) {
    Kinematics kinematics;
    evaluate(q, kinematics);
    return kinematics;
  }

  // t(θ, k) of eq. (8), (dim,), into task_buffer.
  const Vector& task_vector(const Kinematics& kinematics, int k) {
    task.error(x_d.row(k).transpose(), kinematics.x, error_buffer);
    task_buffer = dx_d.row(k).transpose() + alpha * error_buffer;
    return task_buffer;
  }

  // Δθ = J#(θ)·t(θ, k) of eq. (9), (nv,); a singular J names step k.
  Vector velocity(const Kinematics& kinematics, int k) {
    try {
      return inverse.apply_at(model, kinematics.jacobian, task_vector(kinematics, k), kinematics.q);
    } catch (const SingularJacobian& error) {
      throw SingularJacobian(k, error.measure);
    }
  }

  // ∂J/∂θ_i at kinematics.q (one kinematic-Hessian pass).
  std::vector<Matrix> jacobian_derivatives(const Kinematics& kinematics) {
    ++derivative_evaluations;
    return task.jacobian_derivatives(model, data, kinematics.q);
  }

  // ∂J/∂θ_i at kinematics.q: `given` when the caller has them, else one Hessian pass into `computed`.
  const std::vector<Matrix>& jacobian_derivatives(const Kinematics& kinematics, const std::vector<Matrix>* given,
                                                  std::vector<Matrix>& computed) {
    if (given != nullptr) return *given;
    computed = jacobian_derivatives(kinematics);
    return computed;
  }

  // J# as a matrix, (nv, dim), column by column (GeneralizedInverse.matrix).
  Matrix inverse_matrix(const Matrix& jacobian) const;

  // E = ∂e/∂θ at kinematics.q and step k, (dim, nv), for an exact law derivative, which needs the
  // minimum-norm inverse (ClikLaw.exact_error_jacobian).
  Matrix exact_error_jacobian(const Kinematics& kinematics, int k) const;

  // ∂Δθ/∂θ at kinematics.q and step k, (nv, nv): eq. (26) generalised (ClikLaw.velocity_jacobian):
  // column i is (∂_iJ#)t + αJ#E_{·,i}, E = ∂e/∂θ the task's error Jacobian; for a square J
  // J⁻¹(αE − (∂_iJ)Δθ), for a wide J with J# = Jᵀ(JJᵀ)⁻¹ also the null-space term N(∂_iJ)ᵀw,
  // w = (JJᵀ)⁻¹JΔθ, N = I − J#J; −αJ#J when not exact (quasi-Newton). A weighted stack's rows
  // enter scaled by √w (S·J, S·E, S·∂_iJ for J, E, ∂_iJ), as its inverse has them; a prioritized
  // stack's derivative runs through its levels (Inverse::levels_derivative).
  Matrix velocity_jacobian(const Kinematics& kinematics, const Vector& dtheta, int k, bool exact,
                           const std::vector<Matrix>* d_jacobian = nullptr);
};

}  // namespace clik
