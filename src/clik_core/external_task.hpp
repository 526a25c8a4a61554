// A task whose f(θ) and J(θ) come from outside the core: a Python task (clik_pin.tasks.UserTask,
// or a vector task subclassing clik_pin.tasks.Task) called back by the bindings. A vector task
// of m entries: e = x_d − x, x ⊕ v = x + v; everything else (the law, the integrators, the
// solvers, the limits, the run loop) is the core's own.
#pragma once

#include "clik_core/records.hpp"

namespace clik {

struct ExternalTask {
  virtual ~ExternalTask() = default;
  // x = f(q), (m,), and J(q) = ∂x/∂θ, (m, nv), into x and jacobian.
  virtual void kinematics(const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian) = 0;
};

}  // namespace clik
