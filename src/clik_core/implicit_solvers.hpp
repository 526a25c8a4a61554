// The implicit step's solvers (their configurations clik_pin/integrators/fixed_point.py, newton.py) and the rule of
// how many iterations they do (iteration.py), one class each, bound as clik_pin._core.FixedPoint,
// Newton and QuasiNewton. Declared apart from their numerics (solvers.hpp), which solver.cpp
// instantiates for the two laws a step solves (the CLIK law, and the saturated one of
// saturated.hpp), so that the bindings see the classes without the algorithms.
#pragma once

#include "clik_core/errors.hpp"
#include "clik_core/records.hpp"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace clik {

struct ClikLaw;  // law.hpp
struct SaturatedLaw;  // saturated.hpp
template <typename Law>
struct ImplicitProblem;  // integrator.hpp

// Newton: step tolerance and cap when the rule gives none (newton.DEFAULT_TOL, DEFAULT_NEWTON_CAP).
constexpr double DEFAULT_NEWTON_TOL = 1e-12;  // [rad]
constexpr int DEFAULT_NEWTON_CAP = 50;

// How many iterations an implicit step does (iteration.IterationRule): the paper's
// M = ⌊5(1+α)⌋ of eq. (52), a fixed count, or a tolerance on the alteration with a cap.
struct IterationRule {
  bool paper = true;  // M = ⌊5(1+α)⌋, eq. (52)
  int count = 0;      // a fixed count when > 0
  double tol = NaN;   // a tolerance on the alteration (NaN: none), with `cap`
  int cap = 1000;

  // (max_iterations, tol) for gain alpha [1/s] (IterationRule.budget); InvalidArgument where
  // eq. (52) gives more iterations than an int holds.
  std::pair<int, double> budget(double alpha) const {
    if (paper) {
      const double iterations = std::floor(5.0 * (1.0 + alpha));
      if (!(iterations <= static_cast<double>(std::numeric_limits<int>::max())))
        throw InvalidArgument("the paper's rule M = floor(5(1+α)) gives too many iterations per step at α = " +
                              std::to_string(alpha));
      return {static_cast<int>(iterations), NaN};
    }
    if (count > 0) return {count, NaN};
    return {cap, tol};
  }
  // (cap, tol) of a Newton-type solve (newton.newton_budget): the tolerance's own, a count with
  // DEFAULT_NEWTON_TOL, or the paper's rule as DEFAULT_NEWTON_CAP and DEFAULT_NEWTON_TOL.
  std::pair<int, double> newton_budget() const {
    if (!std::isnan(tol)) return {cap, tol};
    if (count > 0) return {count, DEFAULT_NEWTON_TOL};
    return {DEFAULT_NEWTON_CAP, DEFAULT_NEWTON_TOL};
  }
};

// One solver of the implicit equation of a step, eqs. (10)-(11): θ[k+1] from the problem
// (ImplicitProblem) the integrator sets up. Read-only once built.
class ImplicitSolver {
 public:
  virtual ~ImplicitSolver() = default;
  virtual StepRecord solve(ImplicitProblem<ClikLaw>& problem) const = 0;
  virtual StepRecord solve(ImplicitProblem<SaturatedLaw>& problem) const = 0;
};

// Algorithm 1, steps 2-4: the fixed-point iteration of eqs. (14)-(15) under its rule (FixedPoint).
class FixedPoint final : public ImplicitSolver {
 public:
  explicit FixedPoint(IterationRule rule_ = IterationRule()) : rule(rule_) {}
  StepRecord solve(ImplicitProblem<ClikLaw>& problem) const override;
  StepRecord solve(ImplicitProblem<SaturatedLaw>& problem) const override;

  IterationRule rule;
};

// Damped Newton iteration on R(z) = (z ⊖ θ[k]) − T_s(1−ϑ)Δθ[k] − T_sϑΔθ(z, k+1) = 0 with the full
// derivative of eq. (26) (newton.Newton); its cap and tolerance from the rule (newton_budget).
class Newton : public ImplicitSolver {
 public:
  // guess_current: the first guess is θ[k] ("current"), else Algorithm 1's step 1 ("predictor");
  // task_residual: the merit is ‖J(z)·R(z)‖ ("task", square J only), else ‖R(z)‖ ("joint").
  Newton(const IterationRule& rule, bool guess_current_, bool task_residual_)
      : Newton(rule, guess_current_, task_residual_, true) {}
  StepRecord solve(ImplicitProblem<ClikLaw>& problem) const override;
  StepRecord solve(ImplicitProblem<SaturatedLaw>& problem) const override;

  bool exact;  // eq. (26) with its Hessian term; false: ∂Δθ/∂θ ≈ −αJ#J (QuasiNewton)
  bool guess_current, task_residual;
  int cap;
  double tol;  // [rad] on ‖δ‖∞

 protected:
  Newton(const IterationRule& rule, bool guess_current_, bool task_residual_, bool exact_)
      : Newton(rule.newton_budget(), guess_current_, task_residual_, exact_) {}

 private:
  Newton(std::pair<int, double> budget, bool guess_current_, bool task_residual_, bool exact_)
      : exact(exact_), guess_current(guess_current_), task_residual(task_residual_), cap(budget.first),
        tol(budget.second) {}
};

// Quasi-Newton: eq. (26) without its Hessian term, on the joint-space residual (newton.QuasiNewton).
class QuasiNewton final : public Newton {
 public:
  QuasiNewton(const IterationRule& rule, bool guess_current_) : Newton(rule, guess_current_, false, false) {}
};

}  // namespace clik
