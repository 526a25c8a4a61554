// Shared types of the compiled core: Pinocchio, Eigen aliases and the two errors it raises.
#pragma once

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <Eigen/Dense>

#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace clik {

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
// Paths as numpy hands them over: C-contiguous rows, one per step.
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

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

// ‖v‖∞, NaN if any entry is NaN (clik_pin.integrators.fixed_point.max_abs).
inline double max_abs(const Eigen::Ref<const Vector>& v) {
  double largest = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    const double a = std::abs(v[i]);
    if (std::isnan(a)) return NaN;
    if (a > largest) largest = a;
  }
  return largest;
}

inline bool all_finite(const Eigen::Ref<const Vector>& v) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

}  // namespace clik
