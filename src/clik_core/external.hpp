// What the core calls back instead of computing itself: a task or a generalized inverse of the
// user's (Python objects, called by the bindings: PythonTask, PythonInverse). Everything else
// (the law, the integrators, the solvers, the limits, the run loop) is the core's own.
#pragma once

#include "clik_core/records.hpp"

namespace clik {

// A vector task of m entries (clik_pin.tasks.UserTask, or a vector clik_pin.tasks.Task subclass):
// f and J from outside, e = x_d − x, x ⊕ v = x + v.
struct ExternalTask {
  virtual ~ExternalTask() = default;
  // x = f(q), (m,), and J(q) = ∂x/∂θ, (m, nv), into x and jacobian.
  virtual void kinematics(const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian) = 0;
};

// A generalized inverse (a clik_pin.inverse.GeneralizedInverse subclass): Δθ = J#·t, eq. (9),
// for any J the core hands it (the task's, or its columns for the joints the limits leave free).
// A singular J is reported as SingularJacobian (errors.hpp), as the built-in inverses do.
struct ExternalInverse {
  virtual ~ExternalInverse() = default;
  virtual Vector apply(const Matrix& jacobian, const Vector& task_vector) = 0;
};

}  // namespace clik
