// What a compiled solver is built from: a typed description of one CLIK solver (task, inverse,
// law, method, implicit solver, limits), filled by the bindings from clik_pin.backend's
// configuration and checked once, when the Solver is built (solver.cpp).
#pragma once

#include "clik_core/external.hpp"
#include "clik_core/implicit_solvers.hpp"
#include "clik_core/records.hpp"

#include <memory>

#include <optional>
#include <string>
#include <vector>

namespace clik {

struct Inverse;  // inverse.hpp
struct Task;  // tasks.hpp

// Joint limits clamped after each ⊕ (clik_pin.limits.JointClamp), bound as clik_pin._core.ClampLimits.
struct ClampLimits {
  Vector lower, upper;  // (nq,), ∓inf where unbounded
  Vector max_step;      // (nv,) velocity limits · T_s; empty for none
};

// Joint limits kept as constraints of the step, SNS (clik_pin.saturation.VelocityBounds), bound as
// clik_pin._core.SaturationLimits.
struct SaturationLimits {
  std::vector<long> q_index, v_index;  // configuration and tangent index of each bounded coordinate
  Vector lower, upper;                 // θ_min, θ_max of each, (b,)
  Vector max_speed;                    // |θ̇_i| limit, inf where none, (nv,)
};

// One method of the weight table (methods.METHODS), bound as clik_pin._core.Method: ϑ and
// whether Δθ[k+1] is solved for (Algorithm 1) rather than guessed (eq. 13).
struct Method {
  double weight = 0.0;  // ϑ: 0 ee, ½ et/it, 1 ie, ϑ theta
  bool implicit = false;
};

struct SolverConfig {
  // The task (clik_pin._core.Task): one kind, masked, or a stack; the solver runs on a copy.
  std::shared_ptr<const Task> task;
  // J# of eq. (9) as the law applies it (clik_pin._core.Inverse): a primary inverse kind, a stack's
  // weights and levels, task priority's null-space objective.
  std::shared_ptr<const Inverse> inverse;
  // The law (8)-(9), the method's row of the weight table (11) and the step.
  double alpha = 0.0;  // feedback gain α [1/s]
  Method method;
  double dt = 0.0;  // T_s [s]
  // The implicit solver (a bound FixedPoint, Newton or QuasiNewton; null: Algorithm 1 under eq. 52).
  std::shared_ptr<const ImplicitSolver> solver;
  // A target given as a matrix is a rotation when ‖RᵀR − I‖_F ≤ this (clik_pin.poses.ROTATION_TOLERANCE).
  double rotation_tolerance = 1e-6;
  // Joint limits: clamped, saturated (SNS) or none.
  std::optional<ClampLimits> clamp;
  std::optional<SaturationLimits> saturation;
};

}  // namespace clik
