// Shared pieces of the numeric headers: Pinocchio's model, data and spatial algebra, and two vector
// helpers. The units include the algorithms they call themselves (tasks.cpp, solver.cpp).
#pragma once

#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <Eigen/Dense>

#include "clik_core/errors.hpp"
#include "clik_core/records.hpp"

#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace clik {

using Model = pinocchio::Model;
using Data = pinocchio::Data;
using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;

// ‖v‖∞, NaN if any entry is NaN (the alteration of clik_pin.reference.integrator.fixed_point).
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
