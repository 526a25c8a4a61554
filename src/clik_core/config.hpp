// What a compiled solver is built from: a typed description of one CLIK solver (task, inverse,
// law, method, implicit solver, limits), filled by the bindings from clik_pin.backend's
// configuration and checked once, when the Solver is built (solver.cpp).
#pragma once

#include "clik_core/external.hpp"
#include "clik_core/records.hpp"

#include <memory>

#include <optional>
#include <string>
#include <vector>

namespace clik {

class GeneralizedInverse;  // inverse.hpp
class NullSpaceObjective;
class TaskFunction;  // tasks.hpp

// Joint limits clamped after each ⊕ (clik_pin.limits.LimitedSpace).
struct ClampConfig {
  Vector lower, upper;  // (nq,), ∓inf where unbounded
  Vector max_step;      // (nv,) velocity limits · T_s; empty for none
};

// Joint limits kept as constraints of the step, SNS (clik_pin.saturation.VelocityBounds).
struct SaturationConfig {
  std::vector<long> q_index, v_index;  // configuration and tangent index of each bounded coordinate
  Vector lower, upper;                 // θ_min, θ_max of each, (b,)
  Vector max_speed;                    // |θ̇_i| limit, inf where none, (nv,)
};

// One task (clik_pin.tasks): a bound kind (clik_pin._core.PositionTask, …) or the user's task
// around its Python object (external_task_function), and the rows a mask keeps (empty: all). The
// solver's task, and each task of a stack.
struct TaskConfig {
  std::shared_ptr<const TaskFunction> function;  // null for a stack
  std::vector<long> rows;
};

struct SolverConfig : TaskConfig {
  std::vector<TaskConfig> members;  // a stack's tasks, in row order (function is null)
  // The generalized inverse J# of eq. (9): a bound kind (clik_pin._core.MinimumNorm, …) or the
  // user's (UserInverse); and, for task priority, its null-space objective.
  std::shared_ptr<const GeneralizedInverse> inverse;
  std::shared_ptr<const NullSpaceObjective> objective;  // a bound Posture, the user's, or null: none
  // A stack's weights (√w per row, empty: all 1) and priority levels (rows per level).
  Vector row_scale;
  std::vector<long> level_sizes;
  double level_threshold = 0.05, level_max_damping = 0.05;
  // The law (8)-(9) and the method's row of the weight table (11).
  double alpha = 0.0;  // feedback gain α [1/s]
  double weight = 0.0;  // ϑ
  bool implicit = false;
  double dt = 0.0;      // T_s [s]
  // The implicit solver and its iteration rule (Algorithm 1, eq. 52; Newton).
  std::string solver = "fixed-point";  // "fixed-point", "newton", "quasi-newton"
  bool paper = true;                   // M = ⌊5(1+α)⌋, eq. (52)
  int count = 0;                       // a fixed count when > 0
  double tol = NaN;                    // a tolerance on the alteration, with cap
  int cap = 1000;
  std::string guess = "current";    // Newton's first guess: "current" or "explicit"
  std::string residual = "joint";   // Newton's residual space: "joint" or "task"
  int newton_cap = 0;
  double newton_tol = NaN;
  // A target given as a matrix is a rotation when ‖RᵀR − I‖_F ≤ this (clik_pin.poses.ROTATION_TOLERANCE).
  double rotation_tolerance = 1e-6;
  // Joint limits: clamped, saturated (SNS) or none.
  std::optional<ClampConfig> clamp;
  std::optional<SaturationConfig> saturation;
};

}  // namespace clik
