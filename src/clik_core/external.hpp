// What the core calls back instead of computing itself: a task, a generalized inverse or a
// null-space objective of the user's, and an observer of each step. The first three are the
// bound base classes clik_pin._core.TaskBase, InverseBase and ObjectiveBase, which
// clik_pin.tasks.Task, clik_pin.inverse.GeneralizedInverse and NullSpaceObjective derive from:
// a Python subclass's methods are called through nanobind trampolines (bindings.cpp). Everything
// else (the law, the integrators, the solvers, the limits, the run loop) is the core's own.
#pragma once

#include "clik_core/records.hpp"

#include <vector>

namespace clik {

// A task of the user's (clik_pin.tasks.UserTask, or a clik_pin.tasks.Task subclass): f and J
// from outside. A vector task has e = x_d − x and x ⊕ v = x + v; a task on a Lie group of its
// own (own_group()) gives its error e = x_d ⊖ x and its x ⊕ v too, eq. (8).
struct ExternalTask {
  virtual ~ExternalTask() = default;
  // What the task is, stated when a solver is built from it (the bindings, from
  // clik_pin.backend): on a group of its own (own ⊖ and ⊕), and whether it gives ∂J/∂θ.
  bool on_own_group = false;
  bool gives_derivatives = false;
  // x = f(q), (value_size,), and J(q) = ∂x/∂θ in the tangent of the task, (dim, nv).
  virtual void kinematics(const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian) = 0;
  bool own_group() const { return on_own_group; }
  // e = x_d ⊖ x, (dim,), into out.
  virtual void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) {
    out = x_d - x;
  }
  // x ⊕ v, (value_size,); v has shape (dim,).
  virtual Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) { return x + v; }
  // For Newton (eq. 26) and Theorem 1's ν (eq. 16), when the task gives them (has_derivatives()):
  // ∂J/∂θ_i for every tangent direction i, nv matrices of (dim, nv), and E = ∂e/∂θ at fixed x_d,
  // (dim, nv) (−J for a vector task).
  bool has_derivatives() const { return gives_derivatives; }
  virtual std::vector<Matrix> jacobian_derivatives(const Eigen::Ref<const Vector>& q) = 0;
  virtual Matrix error_jacobian(const Eigen::Ref<const Vector>& /*x_d*/, const Eigen::Ref<const Vector>& /*x*/,
                                const Matrix& jacobian) {
    return -jacobian;
  }
};

// A generalized inverse (a clik_pin.inverse.GeneralizedInverse subclass): Δθ = J#·t, eq. (9),
// for any J the core hands it (the task's, or its columns for the joints the limits leave free).
// One with a term of its own at the configuration (uses_configuration(), its apply_at) is
// called with θ too. A singular J is reported as SingularJacobian (errors.hpp), as the
// built-in inverses do.
struct ExternalInverse {
  virtual ~ExternalInverse() = default;
  // Whether apply_at has a term of its own, stated when a solver is built from it (bindings).
  bool at_configuration = false;
  virtual Vector apply(const Matrix& jacobian, const Vector& task_vector) = 0;
  bool uses_configuration() const { return at_configuration; }
  virtual Vector apply_at(const Matrix& jacobian, const Vector& task_vector, const Vector& /*q*/) {
    return apply(jacobian, task_vector);
  }
};

// A null-space objective of task priority (a clik_pin.inverse.NullSpaceObjective subclass):
// the joint velocity z(θ), (nv,), that Δθ = J#t + (I − J#J)z adds.
struct ExternalObjective {
  virtual ~ExternalObjective() = default;
  virtual Vector velocity(const Vector& q) = 0;
};

// Told of each step of a run as it ends (clik_pin.run's callback); what it raises ends the run.
struct StepObserver {
  virtual ~StepObserver() = default;
  virtual void after_step(int k, const StepRecord& step) = 0;
};

}  // namespace clik
