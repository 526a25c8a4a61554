// The CLIK law and step with joint limits as constraints (SNS, saturation.hpp)
// (clik_pin/reference/saturated.py).
//
// SaturatedLaw wraps the ClikLaw: every velocity it hands to an integrator, Δθ[k] of eq. (12)
// and each Δθ̃[k+1] of eqs. (13)-(14) inside the implicit iteration or a Newton solve, is
// saturated into the velocity box of the current step, set by SaturatingIntegrator from θ[k].
// Newton solvers get the derivative of the saturated law (velocity_jacobian).
#pragma once

#include "clik_core/saturation.hpp"
#include "clik_core/solvers.hpp"

#include <tuple>

namespace clik {

// A final θ[k+1] further than this outside its velocity box (an unconverged Newton step) is a clamp.
constexpr double CLIP_TOLERANCE = 1e-9;  // [rad or m]

struct SaturatedLaw {
  ClikLaw& law;
  VelocityBounds bounds;
  double dt;
  const double& alpha;  // the wrapped law's α [1/s]
  Kinematics scratch;  // the pass of a fixed-point iteration, reused
  Vector lower, upper, lower_slack, upper_slack;  // the step's velocity box, (nv,)
  std::optional<Saturation> first, last;          // Δθ[k] and the latest velocity of the step
  Vector last_q;                                  // where `last` was computed, with last_k
  int last_k = -1;
  int step_k = 0;

  SaturatedLaw(ClikLaw& law_, VelocityBounds bounds_, double dt_)
      : law(law_), bounds(std::move(bounds_)), dt(dt_), alpha(law_.alpha) {}

  // Set the velocity box of the step from θ[k] (SaturatedLaw.begin_step).
  void begin_step(const Vector& q_k, int k) {
    bounds.box(q_k, dt, lower, upper);
    set_box(k);
  }

  // Use the box [lower, upper] already set for step k (begin_step; the tests' probe sets its own).
  void set_box(int k) {
    lower_slack.resize(lower.size());
    upper_slack.resize(upper.size());
    for (Eigen::Index i = 0; i < lower.size(); ++i) {
      lower_slack[i] = lower[i] - BOX_SLACK * std::max(1.0, std::abs(lower[i]));
      upper_slack[i] = upper[i] + BOX_SLACK * std::max(1.0, std::abs(upper[i]));
    }
    first.reset();
    last.reset();
    step_k = k;
  }

  void evaluate(const Vector& q, Kinematics& out) { law.evaluate(q, out); }
  Kinematics evaluate(const Vector& q) { return law.evaluate(q); }
  std::vector<Matrix> jacobian_derivatives(const Kinematics& kinematics) { return law.jacobian_derivatives(kinematics); }

  // The saturated velocity at `kinematics` for step k, with its held joints and task scale
  // (SaturatedLaw.saturation); the result at the same θ and k is reused. A singular J names k.
  const Saturation& saturation(const Kinematics& kinematics, int k) {
    if (last && last_k == k && last_q.size() == kinematics.q.size() && last_q == kinematics.q) return *last;
    Vector unconstrained = law.velocity(kinematics, k);  // eq. (9); names k if singular
    bool inside = true;
    for (Eigen::Index i = 0; i < unconstrained.size() && inside; ++i)
      inside = unconstrained[i] >= lower_slack[i] && unconstrained[i] <= upper_slack[i];
    Saturation result;
    if (inside) {  // the common case: nothing held; round-off is clipped after the step
      result = Saturation{std::move(unconstrained), Mask::Constant(lower.size(), false), 1.0, -1};
    } else {
      const Vector task_vector = law.task_vector(kinematics, k);
      try {
        result = saturate(kinematics.jacobian, task_vector, lower, upper, law.inverse, std::move(unconstrained));
      } catch (const SingularJacobian& error) {
        throw SingularJacobian(k, error.measure);
      }
    }
    if (k == step_k && !first) first = result;
    last = std::move(result);
    last_q = kinematics.q;
    last_k = k;
    return *last;
  }

  // Δθ of eq. (9) held inside the step's velocity box, (nv,).
  Vector velocity(const Kinematics& kinematics, int k) { return saturation(kinematics, k).velocity; }

  // ∂Δθ/∂θ of the saturated law, (nv, nv), with the held set S and scale s fixed
  // (SaturatedLaw.velocity_jacobian): with Δθ = Δθ_S + J_F#(s·t − J_S·Δθ_S) the rows of the held
  // joints are 0, those of the free ones −J_F#(∂_iJ)Δθ + N_F(∂_iJ_F)ᵀw + sαJ_F#E e_i,
  // w = (J_F J_Fᵀ)⁻¹J_F Δθ_F, E = ∂e/∂θ the task's error Jacobian (−J for vector tasks; −J when not
  // exact): the law's own derivative (eq. 26) when nothing is held and s = 1.
  Matrix velocity_jacobian(const Kinematics& kinematics, const Vector& dtheta, int k, bool exact,
                           const std::vector<Matrix>* d_jacobian = nullptr) {
    const Saturation& result = saturation(kinematics, k);
    if (result.scale == 1.0 && !result.saturated.any())
      return law.velocity_jacobian(kinematics, dtheta, k, exact, d_jacobian);
    const Matrix& jacobian = kinematics.jacobian;
    const Eigen::Index rows = jacobian.rows(), nv = jacobian.cols();
    const Mask free = !result.saturated;
    const Eigen::Index count = free.count();
    Matrix derivative = Matrix::Zero(nv, nv);
    if (count == 0) return derivative;
    std::vector<Eigen::Index> index;
    for (Eigen::Index i = 0; i < nv; ++i)
      if (free[i]) index.push_back(i);
    const Matrix reduced = columns_of(jacobian, free);
    if (law.inverse.prioritized() && law.inverse.objective == nullptr) {
      const Matrix rows_free = prioritized_rows(kinematics, dtheta, k, exact, d_jacobian, result, reduced);
      for (Eigen::Index j = 0; j < count; ++j) derivative.row(index[j]) = rows_free.row(j);
      return derivative;
    }
    const Matrix pinv = law.inverse_matrix(reduced);  // (count, m)
    Matrix rows_free;
    if (!exact) {
      rows_free = -result.scale * law.alpha * (pinv * jacobian);
    } else {
      rows_free = result.scale * law.alpha * (pinv * law.exact_error_jacobian(kinematics, k));
      std::vector<Matrix> computed;
      const std::vector<Matrix>& derivatives = law.jacobian_derivatives(kinematics, d_jacobian, computed);
      Matrix d_jacobian_dtheta(rows, nv);  // column i: (∂_i J) Δθ
      for (Eigen::Index i = 0; i < nv; ++i) d_jacobian_dtheta.col(i) = derivatives[i] * dtheta;
      rows_free -= pinv * d_jacobian_dtheta;
      if (count > rows) {  // wide J_F: the null-space term of ∂J_F#
        Vector dtheta_free(count);
        for (Eigen::Index j = 0; j < count; ++j) dtheta_free[j] = dtheta[index[j]];
        const Vector w = lu_solve(reduced * reduced.transpose(), reduced * dtheta_free);
        const Matrix null = Matrix::Identity(count, count) - pinv * reduced;
        Matrix transposed_w(count, nv);  // column i: (∂_i J_F)ᵀ w
        for (Eigen::Index i = 0; i < nv; ++i)
          transposed_w.col(i) = columns_of(derivatives[i], free).transpose() * w;
        rows_free += null * transposed_w;
      }
    }
    for (Eigen::Index j = 0; j < count; ++j) derivative.row(index[j]) = rows_free.row(j);
    return derivative;
  }

  // The free joints' rows of ∂Δθ/∂θ under a prioritized stack's limits, (count, nv)
  // (SaturatedLaw._prioritized_velocity_jacobian): with S, s and the scaled level fixed,
  // Δθ_F = J_F#(D·t − J·Δθ_S), D the rows' scales; the levels' recursion differentiated
  // (Inverse::levels_derivative) with ∂_i r = D·α·E e_i − (∂_iJ)Δθ_S; −αJ_F#·D·J when not exact.
  Matrix prioritized_rows(const Kinematics& kinematics, const Vector& dtheta, int k, bool exact,
                          const std::vector<Matrix>* d_jacobian, const Saturation& result, const Matrix& reduced) {
    const Matrix& jacobian = kinematics.jacobian;
    const Eigen::Index rows = jacobian.rows(), nv = jacobian.cols();
    if (result.level < 0 && result.scale == 0.0) return Matrix::Zero(reduced.cols(), nv);  // Δθ = Δθ_S
    const Vector scales = row_scales(result, rows);
    if (!exact) return -law.alpha * (law.inverse_matrix(reduced) * (scales.asDiagonal() * jacobian));
    const Matrix error_jacobian = law.exact_error_jacobian(kinematics, k);
    std::vector<Matrix> computed;
    const std::vector<Matrix>& derivatives = law.jacobian_derivatives(kinematics, d_jacobian, computed);
    const Mask free = !result.saturated;
    Vector held_velocity = dtheta;
    for (Eigen::Index i = 0; i < nv; ++i)
      if (free[i]) held_velocity[i] = 0.0;
    const Vector task = scales.cwiseProduct(law.task_vector(kinematics, k)) - jacobian * held_velocity;
    Matrix d_task = scales.asDiagonal() * (law.alpha * error_jacobian);
    std::vector<Matrix> d_free(static_cast<std::size_t>(nv));
    for (Eigen::Index i = 0; i < nv; ++i) {
      const auto d = static_cast<std::size_t>(i);
      d_task.col(i) -= derivatives[d] * held_velocity;
      d_free[d] = columns_of(derivatives[d], free);
    }
    return law.inverse.levels_derivative(reduced, task, d_free, d_task);
  }

  // The scale of each row of t in a saturated step, (m,): each level's (Saturation::level_scales) on
  // its rows (saturated._row_scales).
  Vector row_scales(const Saturation& result, Eigen::Index rows) const {
    const auto& sizes = law.inverse.level_sizes;
    const Vector per_level = result.level_scales(static_cast<Eigen::Index>(sizes.size()));
    Vector scales(rows);
    Eigen::Index start = 0;
    for (std::size_t level = 0; level < sizes.size(); ++level) {
      scales.segment(start, sizes[level]).setConstant(per_level[static_cast<Eigen::Index>(level)]);
      start += sizes[level];
    }
    return scales;
  }

  // Joints held, task scale and a prioritized stack's scale per level (empty otherwise) of the step
  // just made: the union and minima over Δθ[k] and the last Δθ[k+1] (SaturatedLaw.step_limits).
  std::tuple<Mask, double, Vector> step_limits() const {
    Mask held = Mask::Constant(bounds.max_speed.size(), false);
    double scale = 1.0;
    const auto levels = law.inverse.prioritized() ? static_cast<Eigen::Index>(law.inverse.level_sizes.size()) : 0;
    Vector level_scale = Vector::Ones(levels);
    for (const auto* result : {&first, &last}) {
      if (!*result) continue;
      held = held || (*result)->limiting();
      if ((*result)->scale < scale) scale = (*result)->scale;
      if (levels) level_scale = level_scale.cwiseMin((*result)->level_scales(levels));
    }
    return {held, scale, level_scale};
  }
};

// An integrator whose steps keep the joint limits: sets the law's box, then steps
// (saturated.SaturatingIntegrator).
struct SaturatingIntegrator {
  Integrator<SaturatedLaw> integrator;
  SaturatedLaw& law;
  Space& space;
  Mask last_saturated;      // joints held at a bound in the last step, (nv,)
  double last_scale = 1.0;  // task scale of the last step
  Vector last_level_scale;  // a prioritized stack's scale per level in the last step, (L,); empty otherwise

  SaturatingIntegrator(Integrator<SaturatedLaw> integrator_, SaturatedLaw& law_)
      : integrator(std::move(integrator_)), law(law_), space(integrator.space),
        last_saturated(Mask::Constant(law_.bounds.max_speed.size(), false)) {}

  // θ[k+1] from θ[k], inside the limits; `kinematics_k` is the pass at θ[k] if already made.
  StepRecord step(const Vector& q_k, int k, const Kinematics* kinematics_k = nullptr) {
    law.begin_step(q_k, k);
    StepRecord record = integrator.step(q_k, k, kinematics_k);
    std::tie(last_saturated, last_scale, last_level_scale) = law.step_limits();
    // In the box up to round-off when the implicit equation was solved; an unconverged (e.g.
    // Newton) step may leave it: clip it back, so the limits hold anyway.
    const double dt = integrator.dt;
    const Vector velocity = space.difference(q_k, record.q) / dt;
    double excess = 0.0;
    for (Eigen::Index i = 0; i < velocity.size(); ++i)
      excess = std::max(excess, std::max(std::max(law.lower[i] - velocity[i], velocity[i] - law.upper[i]), 0.0));
    excess *= dt;
    if (excess > 0.0) {
      if (excess > CLIP_TOLERANCE)  // a real clip, not round-off: the clipped joints were held
        for (Eigen::Index i = 0; i < velocity.size(); ++i)
          if (velocity[i] < law.lower[i] || velocity[i] > law.upper[i]) last_saturated[i] = true;
      record.q = space.integrate(q_k, dt * clip(velocity, law.lower, law.upper));
    }
    if (law.bounds.violation(record.q) > 0.0) law.bounds.clip(record.q);
    return record;
  }
};

}  // namespace clik
