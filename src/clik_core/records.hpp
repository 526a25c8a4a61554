// The records of the compiled core's runs and steps: plain Eigen, no Pinocchio, so that the
// binding unit (bindings.cpp) converts them without compiling the numerics.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <limits>

namespace clik {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;
// Paths as numpy hands them over: C-contiguous rows, one per step.
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using ByteVector = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>;

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

// What one step θ[k] → θ[k+1] did (base.StepRecord).
struct StepRecord {
  Vector q;
  int iterations = 0;
  double alteration = NaN;
  double ratio = NaN;
  bool converged = true;
  int evaluations = 1;
  double residual = NaN;
};

// What one control cycle did (Solver::step), kept by the caller beside its pin.Data (the
// controller's clik_pin._core.StepData): the step's record, the joints held at a limit, (nv,)
// (those the clamp clipped, with the clamp), and the task scale (the velocity scale, with the
// clamp). A step that fails leaves the last one's.
struct CycleData {
  StepRecord record;
  ByteVector held;
  double scale = 1.0;
};

// Why a run stopped; the Python side writes the message (simulate.StopRule).
enum class Stop : int { none = 0, non_finite = 1, configuration = 2, error = 3, singular = 4 };

struct RunRecords {
  RowMatrix q, x, error;  // (N+1, ·); rows [0, kept) are valid
  Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1> iterations, evaluations;
  Vector alteration, ratio, residual;
  Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1> converged;
  // limits: the clamp's coordinates clipped by the last ⊕ of each step (N, nq), or the
  // saturation's joints held at a bound (N, nv); the step's velocity or task scale (N,)
  Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> clamped, saturated;
  Vector scale;
  // a prioritized stack's scale of each level per step (N, L): 1 above the level the SNS scaled,
  // its s there, 0 below (the minimum over Δθ[k] and the last Δθ[k+1]); empty otherwise
  RowMatrix level_scale;
  // σ_min/σ_max of the task Jacobian at each recorded θ[k], (N+1,); NaN where θ[k] is not finite
  // (clik_pin/status.py, relative_singular_measures: the run's verdict reads it)
  Vector singular_measure;
  int kept = 1;
  int recorded_steps = 0;  // steps whose records were written (callback calls on the Python path)
  Stop stop = Stop::none;
  int stop_step = -1;
  double stop_value = NaN;  // ‖e‖ for Stop::error, the measure for Stop::singular
  int singular_k = -1;
};

// Theorem 1 along a run (theorem1.hpp, clik_pin/study/theorem1.py run_bound).
struct RunBound {
  double eta = 0.0;          // η = max_k ‖J#(θ[k])‖∞ [rad/m]; inf if J was singular somewhere
  double nu = 0.0;           // ν = max_k max_i ‖∂_{θ_i}J(θ[k])‖∞ (eq. 16) [m/rad²]
  double dtheta_next = 0.0;  // max_k ‖Δθ[k+1]‖∞ [rad/s]; inf if J was singular somewhere
  Vector radius, norm;       // ρ(D_k) and ‖D_k‖∞ per step, D = ∂Δθ/∂θ at θ[k+1] (eq. 26); NaN: not measured
};

}  // namespace clik
