// The shared integrator: the update law (11) and Algorithm 1's first step for every method
// (clik_pin/reference/integrator.py; clik_pin/integrators/methods.py, iteration.py, space.py, and clik_pin/limits.py).
#pragma once

#include "clik_core/config.hpp"
#include "clik_core/law.hpp"

namespace clik {

// θ ⊕ v and θ1 ⊖ θ0 of the model (space.PinocchioSpace), with the joint limits of
// limits.JointClamp when set (reference.clamp.LimitedSpace): clamp(θ ⊕ s·v) with s = min(1, min_i v̇_max,i T_s / |v_i|).
struct Space {
  const Model& model;
  bool limited = false;
  Vector lower, upper;  // (nq,), ∓inf where unbounded
  Vector max_step;      // (nv,) = velocity limits · T_s; empty for none
  std::vector<Eigen::Index> last_clamped;
  double last_scale = 1.0;

  explicit Space(const Model& model_) : model(model_) {}

  Vector integrate(const Vector& q, const Vector& v) {
    if (!limited) return pinocchio::integrate(model, q, v);
    double scale = 1.0;
    for (Eigen::Index i = 0; i < max_step.size(); ++i) {
      const double magnitude = std::abs(v[i]);
      if (magnitude > max_step[i]) scale = std::min(scale, max_step[i] / magnitude);
    }
    const Vector moved = pinocchio::integrate(model, q, scale < 1.0 ? Vector(scale * v) : v);
    Vector clamped = moved;
    last_clamped.clear();
    for (Eigen::Index i = 0; i < moved.size(); ++i) {
      clamped[i] = std::min(std::max(moved[i], lower[i]), upper[i]);  // np.clip, NaN stays NaN
      if (!(clamped[i] == moved[i])) last_clamped.push_back(i);
    }
    last_scale = scale;
    return clamped;
  }

  Vector difference(const Vector& q0, const Vector& q1) const { return pinocchio::difference(model, q0, q1); }

  // The same into `out`, its buffer reused from call to call (the fixed-point iteration's).
  void integrate(const Vector& q, const Vector& v, Vector& out) {
    if (limited) {
      out = integrate(q, v);
      return;
    }
    out.resize(model.nq);
    pinocchio::integrate(model, q, v, out);
  }

  void difference(const Vector& q0, const Vector& q1, Vector& out) const {
    out.resize(model.nv);
    pinocchio::difference(model, q0, q1, out);
  }
};

// Eq. (11) with ψ of eq. (44): θ[k] ⊕ T_s((1−ϑ)Δθ[k] + ϑΔθ[k+1]) (base.update_law).
inline Vector update_law(Space& space, const Vector& q_k, double dt, double weight, const Vector& dq_k,
                         const Vector* dq_next) {
  if (weight == 0.0 || dq_next == nullptr) return space.integrate(q_k, dt * dq_k);
  return space.integrate(q_k, dt * ((1.0 - weight) * dq_k + weight * *dq_next));
}

// The implicit equation of one step, eqs. (10)-(11) (base.ImplicitProblem), for a law with
// ClikLaw's interface (the CLIK law, or the saturated one of saturated.hpp).
template <typename Law>
struct ImplicitProblem {
  Law& law;
  Space& space;
  double dt;
  double weight;
  int k;
  Vector q_k;
  Vector dq_k;
  Vector q_guess;
  double alpha;
  int evaluations;
  Vector explicit_part;  // (1−ϑ)Δθ[k], the explicit part of eq. (11): once per step
  Vector step_buffer;    // T_s ψ of one evaluation of the update law

  ImplicitProblem(Law& law_, Space& space_, double dt_, double weight_, int k_, Vector q_k_, Vector dq_k_,
                  Vector q_guess_, double alpha_, int evaluations_)
      : law(law_), space(space_), dt(dt_), weight(weight_), k(k_), q_k(std::move(q_k_)), dq_k(std::move(dq_k_)),
        q_guess(std::move(q_guess_)), alpha(alpha_), evaluations(evaluations_),
        explicit_part((1.0 - weight_) * dq_k) {}

  // The update law (11)/(43): θ[k] ⊕ T_s((1−ϑ)Δθ[k] + ϑΔθ[k+1]) (ImplicitProblem.update), into
  // `out`, without allocating once the buffers have their sizes.
  void update(const Vector& dq_next, Vector& out) {
    step_buffer = explicit_part + weight * dq_next;
    step_buffer *= dt;
    space.integrate(q_k, step_buffer, out);
  }
};

}  // namespace clik
