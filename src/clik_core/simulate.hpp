// The loop over k = 0..N−1 and its stop rules (clik_pin/simulate.py, simulate()).
//
// One kinematics pass per state: the pass at θ[k+1] gives the recorded x[k+1] and e[k+1] and
// is handed to the next step as its pass at θ[k].
#pragma once

#include "clik_core/saturated.hpp"
#include "clik_core/solver.hpp"

#include <cstdint>

namespace clik {

struct StopRule {
  double max_error = 1e6;
  double max_configuration = 1e6;

  // Stop::none, or why θ[k] and e[k] mean divergence (StopRule.check); `value` gets ‖e‖.
  Stop check(const Vector& q, const Vector& error, double& value) const {
    if (!(all_finite(q) && all_finite(error))) return Stop::non_finite;
    if (q.size() && q.cwiseAbs().maxCoeff() > max_configuration) return Stop::configuration;
    const double norm = error.norm();
    if (norm > max_error) {
      value = norm;
      return Stop::error;
    }
    return Stop::none;
  }
};

// What the limits did in step k, into the records: the clamp of a limited space...
inline void record_limits(const Integrator<ClikLaw>& integrator, RunRecords& out, int k) {
  if (!integrator.space.limited) return;
  for (Eigen::Index i : integrator.space.last_clamped) out.clamped(k, i) = 1;
  out.scale[k] = integrator.space.last_scale;
}

// ...or the saturation's held joints and task scale, and a prioritized stack's scale per level.
inline void record_limits(const SaturatingIntegrator& integrator, RunRecords& out, int k) {
  for (Eigen::Index i = 0; i < integrator.last_saturated.size(); ++i)
    if (integrator.last_saturated[i]) out.saturated(k, i) = 1;
  out.scale[k] = integrator.last_scale;
  if (out.level_scale.size() != 0) out.level_scale.row(k) = integrator.last_level_scale.transpose();
}

inline void allocate_limits(const Integrator<ClikLaw>& integrator, RunRecords& out, int n_steps) {
  if (!integrator.space.limited) return;
  out.clamped = decltype(out.clamped)::Zero(n_steps, integrator.law.model.nq);
  out.scale = Vector::Ones(n_steps);
}

inline void allocate_limits(const SaturatingIntegrator& integrator, RunRecords& out, int n_steps) {
  out.saturated = decltype(out.saturated)::Zero(n_steps, integrator.law.law.model.nv);
  out.scale = Vector::Ones(n_steps);
  const Inverse& inverse = integrator.law.law.inverse;
  if (inverse.prioritized())
    out.level_scale = RowMatrix::Ones(n_steps, static_cast<Eigen::Index>(inverse.level_sizes.size()));
}

// Integrate from θ[0] = q0 over the law's path with `integrator` (an Integrator<ClikLaw> or a
// SaturatingIntegrator, both stepping `law`); a singular J stops the run (the caller raises or
// marks it, on_singular). `observer`, if not null, is told of each step as it ends.
template <typename Stepping>
RunRecords simulate(Stepping& integrator, ClikLaw& law, const Vector& q0, const StopRule& rule,
                    StepObserver* observer = nullptr) {
  const int n_steps = static_cast<int>(law.x_d.rows()) - 1;
  const Eigen::Index nq = law.model.nq;
  RunRecords out;
  out.q.resize(n_steps + 1, nq);
  out.x.resize(n_steps + 1, law.task.value_size);
  out.error.resize(n_steps + 1, law.task.dim());
  out.iterations = decltype(out.iterations)::Zero(n_steps);
  out.evaluations = decltype(out.evaluations)::Zero(n_steps);
  out.alteration = Vector::Constant(n_steps, NaN);
  out.ratio = Vector::Constant(n_steps, NaN);
  out.residual = Vector::Constant(n_steps, NaN);
  out.converged = decltype(out.converged)::Ones(n_steps);
  out.singular_measure = Vector::Constant(n_steps + 1, NaN);
  allocate_limits(integrator, out, n_steps);

  Kinematics kinematics;  // the pass at θ[k], reused from step to step
  Vector error;
  auto record_state = [&](int k, const Vector& q_k) {
    law.evaluate(q_k, kinematics);
    law.task.error(law.x_d.row(k).transpose(), kinematics.x, error);
    out.error.row(k) = error.transpose();
    out.q.row(k) = q_k.transpose();
    out.x.row(k) = kinematics.x.transpose();
    if (all_finite(q_k)) out.singular_measure[k] = recorded_singular_measure(kinematics.jacobian);
    return rule.check(q_k, error, out.stop_value);
  };

  out.stop = record_state(0, q0);
  if (out.stop != Stop::none) out.stop_step = 0;
  out.kept = 1;
  for (int k = 0; k < n_steps; ++k) {
    if (out.stop != Stop::none) break;
    StepRecord step;
    try {
      step = integrator.step(kinematics.q, k, &kinematics);
    } catch (const SingularJacobian& error) {
      out.stop = Stop::singular;
      out.stop_step = k;
      out.singular_k = error.k;
      out.stop_value = error.measure;
      break;
    }
    out.iterations[k] = step.iterations;
    out.evaluations[k] = step.evaluations;
    out.alteration[k] = step.alteration;
    out.ratio[k] = step.ratio;
    out.residual[k] = step.residual;
    out.converged[k] = step.converged;
    record_limits(integrator, out, k);
    out.recorded_steps = k + 1;
    if (observer != nullptr) observer->after_step(k, step);
    if (!all_finite(step.q)) {
      out.stop = Stop::non_finite;
      out.stop_step = k + 1;
      break;
    }
    out.stop = record_state(k + 1, step.q);
    out.kept = k + 2;
    if (out.stop != Stop::none) {
      out.stop_step = k + 1;
      if (!(all_finite(kinematics.q) && all_finite(error))) out.kept = k + 1;
    }
  }
  return out;
}

}  // namespace clik
