// Solvers of the implicit step and the integrator that calls them
// (fixed_point, newton and Integrator in clik_pin/reference/integrator.py).
#pragma once

#include "clik_core/implicit_solvers.hpp"
#include "clik_core/integrator.hpp"

#include <memory>

namespace clik {

// Alterations below this are at round-off level and give no contraction estimate.
constexpr double ROUND_OFF_ALTERATION = 1e-13;  // [rad]
// With a fixed iteration count, a step counts as converged below this last alteration.
constexpr double CONVERGED_ALTERATION = 1e-8;  // [rad]
// Newton: most halvings while backtracking.
constexpr int MAX_HALVINGS = 30;

// Algorithm 1, steps 2-4: iterate eq. (14) Δθ̃[k+1] = J#(θ̃)·t(θ̃, k+1) and eq. (15)
// θ̃[k+1] = θ[k] ⊕ T_s ψ(Δθ[k], Δθ̃[k+1]) from the guess of step 1 (reference.integrator.fixed_point).
template <typename Law>
StepRecord fixed_point(ImplicitProblem<Law>& problem, const IterationRule& rule) {
  const auto [max_iterations, tol] = rule.budget(problem.alpha);
  const int k1 = problem.k + 1;
  Vector q_tilde = problem.q_guess;
  int evaluations = problem.evaluations;
  double alteration = NaN, previous = NaN, ratio = NaN;
  bool converged = false, stopped = false;
  int iterations = 0;
  Vector q_new, change;  // reused from iteration to iteration
  for (int m = 1; m <= max_iterations; ++m) {
    iterations = m;
    problem.law.evaluate(q_tilde, problem.law.scratch);
    const Vector dq_next = problem.law.velocity(problem.law.scratch, k1);  // eq. (14)
    ++evaluations;
    problem.update(dq_next, q_new);  // eq. (15)
    alteration = 0.0;
    if (q_new.size()) {
      problem.space.difference(q_tilde, q_new, change);
      alteration = max_abs(change);
    }
    if (previous > ROUND_OFF_ALTERATION && alteration > ROUND_OFF_ALTERATION) ratio = alteration / previous;
    previous = alteration;
    q_tilde.swap(q_new);
    if (!std::isfinite(alteration)) {
      stopped = true;
      break;
    }
    if (!std::isnan(tol) && alteration <= tol) {  // step 4
      converged = stopped = true;
      break;
    }
  }
  if (!stopped) converged = std::isnan(tol) && alteration <= CONVERGED_ALTERATION;
  return StepRecord{q_tilde, iterations, alteration, ratio, converged, evaluations, alteration};
}

// The damped Newton iteration of a Newton or QuasiNewton (implicit_solvers.hpp) on one problem
// (newton._NewtonBase).
struct NewtonIteration {
  const Newton& parameters;

  struct State {
    Vector z;
    Kinematics kinematics;
    Vector dq, r;
    double merit;
  };

  // Law and residual at z (one kinematics pass); throws SingularJacobian.
  template <typename Law>
  State state(ImplicitProblem<Law>& problem, const Vector& z) const {
    Law& law = problem.law;
    Kinematics kinematics = law.evaluate(z);
    Vector dq = law.velocity(kinematics, problem.k + 1);  // eq. (14)
    const Vector base = problem.space.difference(problem.q_k, z) - problem.dt * problem.explicit_part;
    Vector r = base - problem.dt * problem.weight * dq;
    const double merit = parameters.task_residual ? (kinematics.jacobian * r).norm() : r.norm();
    return State{z, std::move(kinematics), std::move(dq), std::move(r), merit};
  }

  // D_⊖ = ∂(z ⊖ θ[k])/∂z along z ⊕ δ, (nv, nv).
  template <typename Law>
  Matrix difference_jacobian(const ImplicitProblem<Law>& problem, const Vector& z) const {
    const Model& model = problem.space.model;
    if (model.nq == model.nv) return Matrix::Identity(model.nv, model.nv);
    Matrix out = Matrix::Zero(model.nv, model.nv);
    pinocchio::dDifference(model, problem.q_k, z, out, pinocchio::ARG1);
    return out;
  }

  // Newton step δ at `current` and the Hessian passes it used.
  template <typename Law>
  std::pair<Vector, int> step(ImplicitProblem<Law>& problem, const State& current) const {
    Law& law = problem.law;
    const double c = problem.dt * problem.weight;
    const Vector& r = current.r;
    if (!parameters.exact) {
      // dR/dδ ≈ I + cα P; its inverse is N + P/(1 + cα)
      if (!(law.alpha > 0)) return {-r, 0};
      const Matrix projector = -law.velocity_jacobian(current.kinematics, current.dq, problem.k + 1, false) / law.alpha;
      const double relax = 1.0 / (1.0 + c * law.alpha);
      return {-(r - (1.0 - relax) * (projector * r)), 0};
    }
    const std::vector<Matrix> d_jacobian = law.jacobian_derivatives(current.kinematics);
    const Matrix d_velocity = law.velocity_jacobian(current.kinematics, current.dq, problem.k + 1, true, &d_jacobian);
    const Matrix d_residual = difference_jacobian(problem, current.z) - c * d_velocity;
    if (!parameters.task_residual) return {-lu_solve(d_residual, r), 1};
    const Matrix& jacobian = current.kinematics.jacobian;
    const Eigen::Index nv = r.size();
    if (jacobian.rows() != nv)
      throw InvalidArgument("the task-space residual needs a square task Jacobian, got (" +
                            std::to_string(jacobian.rows()) + ", " + std::to_string(jacobian.cols()) +
                            "); use residual='joint'");
    Matrix matrix = jacobian * d_residual;  // d(J R)/dδ
    for (Eigen::Index i = 0; i < nv; ++i) matrix.col(i) += d_jacobian[i] * r;
    return {-lu_solve(matrix, jacobian * r), 1};
  }

  template <typename Law>
  StepRecord solve(ImplicitProblem<Law>& problem) const {
    Space& space = problem.space;
    int evaluations = problem.evaluations;
    const Vector z0 = parameters.guess_current ? problem.q_k : problem.q_guess;
    State current = state(problem, z0);
    ++evaluations;
    bool converged = false;
    int iterations = 0;
    double step_norm = NaN, previous = NaN, ratio = NaN;
    Vector z_final = z0;
    while (true) {
      if (!std::isfinite(current.merit)) break;
      if (iterations >= parameters.cap) break;
      ++iterations;
      Vector delta;
      try {
        auto [proposed, hessians] = step(problem, current);
        delta = std::move(proposed);
        evaluations += hessians;
      } catch (const SingularJacobian&) {
        break;
      }
      const double norm = delta.size() ? max_abs(delta) : 0.0;
      if (!std::isfinite(norm)) break;
      if (norm <= parameters.tol) {  // converged: take the last, sub-tolerance step unevaluated
        z_final = space.integrate(current.z, delta);
        previous = step_norm;
        step_norm = norm;
        converged = true;
        break;
      }
      double scale = 1.0;
      std::optional<State> trial;
      for (int halving = 0; halving <= MAX_HALVINGS; ++halving) {
        const Vector z_trial = space.integrate(current.z, scale * delta);
        ++evaluations;
        try {
          State candidate = state(problem, z_trial);
          if (candidate.merit <= current.merit) {
            trial = std::move(candidate);
            break;
          }
        } catch (const SingularJacobian&) {
        }
        scale *= 0.5;
      }
      if (!trial) break;  // backtracking failed: report, don't guess
      previous = step_norm;
      step_norm = scale * norm;
      current = std::move(*trial);
      z_final = current.z;
    }
    if (previous > ROUND_OFF_ALTERATION && step_norm > ROUND_OFF_ALTERATION) ratio = step_norm / previous;
    const double residual = current.r.size() ? max_abs(current.r) : 0.0;
    return StepRecord{z_final, iterations, step_norm, ratio, converged && all_finite(z_final), evaluations, residual};
  }
};

// One integration method applied to the law (reference.integrator.Integrator): Δθ[k] from eq. (12) and, for
// ϑ > 0, the first guess Δθ[k+1] from eq. (13), both at θ[k] from one kinematics pass, put into
// the update law (11); implicit methods hand that guess to their solver. `Law` is the CLIK law
// or the saturated one (saturated.hpp).
template <typename Law>
struct Integrator {
  Method method;
  Law& law;
  Space& space;
  double dt;
  std::shared_ptr<const ImplicitSolver> solver;  // never null

  // θ[k+1] from θ[k]; `kinematics_k` is the pass at θ[k] when the caller already made it.
  StepRecord step(const Vector& q_k, int k, const Kinematics* kinematics_k = nullptr) {
    const double weight = method.weight;
    const Kinematics evaluated = kinematics_k == nullptr ? law.evaluate(q_k) : Kinematics();
    const Kinematics& kinematics = kinematics_k == nullptr ? evaluated : *kinematics_k;
    const Vector dq_k = law.velocity(kinematics, k);  // eq. (12)
    if (weight == 0.0 && !method.implicit) return StepRecord{update_law(space, q_k, dt, 0.0, dq_k, nullptr)};
    Vector dq_guess;
    if (weight > 0.0) dq_guess = law.velocity(kinematics, k + 1);  // eq. (13), at θ[k]
    Vector q_guess = update_law(space, q_k, dt, weight, dq_k, weight > 0.0 ? &dq_guess : nullptr);  // eq. (11)
    if (!method.implicit) return StepRecord{q_guess};
    ImplicitProblem<Law> problem(law, space, dt, weight, k, q_k, dq_k, std::move(q_guess), law.alpha, 1);
    return solver->solve(problem);
  }
};

}  // namespace clik
