// The errors the compiled core throws; the bindings turn each into clik_pin's exception of the
// same name (clik_pin/exceptions.py). Kept apart from the numeric headers so that the binding
// unit needs no Pinocchio.
#pragma once

#include <exception>
#include <stdexcept>

namespace clik {

// J# does not exist at step k (clik_pin.exceptions.SingularJacobian); k < 0 means "no step".
struct SingularJacobian : std::exception {
  int k;
  double measure;
  SingularJacobian(int k_, double measure_) : k(k_), measure(measure_) {}
  const char* what() const noexcept override { return "task Jacobian is singular"; }
};

// A bad argument (clik_pin.exceptions.InvalidArgument), with the Python path's message.
struct InvalidArgument : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

// An input the core rejects without a message of its own (a vector of the wrong length, not
// finite, not float64): the Python side then runs its checks, which name the problem.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The caller's model changed since the solver was built (a borrowed model, CoreModel): its
// limits ("limits": the solver is rebuilt from them) or its structure ("structure": nq, nv,
// joints or frames; a new solver is needed).
struct ModelChanged : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace clik
