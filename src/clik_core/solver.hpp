// The compiled solver as the bindings see it: built once from a model and a SolverConfig, then
// used for whole runs (clik_pin.simulate), single control cycles (clik_pin.ClikController) and
// Theorem 1's quantities along a run. Its numerics live in solver.cpp and theorem1.cpp; this
// header needs no Pinocchio algorithm, so the binding unit compiles apart from them.
#pragma once

#include "clik_core/config.hpp"
#include "clik_core/records.hpp"

#include <pinocchio/multibody/fwd.hpp>

#include <memory>
#include <string>
#include <tuple>
#include <utility>

namespace clik {

using Model = pinocchio::Model;
struct ClikLaw;

// The model a solver runs on: the caller's pin.Model itself (borrowed, read live), or a copy
// rebuilt from pin.Model.saveToString() (model.cpp) where the object cannot be read in place.
struct CoreModel {
  std::shared_ptr<const Model> model;
  bool borrowed = false;  // the caller's live model, not a copy

  explicit CoreModel(const std::string& serialized);
  CoreModel(std::shared_ptr<const Model> model_, bool borrowed_) : model(std::move(model_)), borrowed(borrowed_) {}
  int nq() const;
  int nv() const;
  int nframes() const;
};

// The pinocchio::Model inside a pin.Model Python object (a PyObject*), or null when the object
// is not one or pin's bindings are not those the core was built against (pinocchio_objects.cpp).
const Model* model_in_python_object(void* python_object);

// The same for the values a control cycle takes (pinocchio_objects.cpp): a pin.SE3 as its 4×4
// homogeneous matrix, a pin.Quaternion as its 3×3 rotation, a pin.Motion as its 6-vector
// (linear, angular); false when the object is not one (or not of the pin the core was built for).
bool se3_in_python_object(void* python_object, Eigen::Matrix4d& homogeneous);
bool quaternion_in_python_object(void* python_object, Eigen::Matrix3d& rotation);
bool motion_in_python_object(void* python_object, Eigen::Matrix<double, 6, 1>& vector);

using VectorRef = Eigen::Ref<const Vector>;

class Solver {
 public:
  Solver(const CoreModel& model, const SolverConfig& config);
  ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  int nq() const;
  int value_size() const;  // entries of a task value x_d
  int dim() const;         // entries of a task velocity Δx_d and of the error
  long evaluations() const;

  // The whole run from θ[0] = q0 along the path x_d (N+1, value_size), Δx_d (N+1, dim);
  // stops when ‖e‖ or |θ| passes its bound (simulate.StopRule). Touches no Python object but
  // those of a user's task or inverse and the `observer`, told of each step (may be null).
  RunRecords run(const Vector& q0, const RowMatrix& x_d, const RowMatrix& dx_d, double max_error,
                 double max_configuration, StepObserver* observer = nullptr);

  // One control cycle θ[k] → θ[k+1] into `out`, (nq,), and what it did into `cycle`.
  // `x_d_next` / `dx_d_next` may be null: then x_d ⊕ T_s·Δx_d (for the methods that read step
  // k+1) and Δx_d stand in.
  void step(const VectorRef& q, const VectorRef& x_d, const VectorRef& dx_d, const VectorRef* x_d_next,
            const VectorRef* dx_d_next, Eigen::Ref<Vector> out, CycleData& cycle);

  // The stored task value of a target given as a matrix (Task::value_from_matrix), or false.
  bool value_from_matrix(const Eigen::Ref<const Matrix>& m, Vector& out) const;

  // Theorem 1's quantities along the configurations q (K+1, nq) of a run on this path (theorem1.cpp).
  RunBound bound_along(const RowMatrix& q, const RowMatrix& x_d, const RowMatrix& dx_d);

  struct State;  // the numerics (solver_state.hpp)

 private:
  void held_limits(CycleData& cycle) const;
  // The law with its path set (solver.cpp): what Theorem 1's analysis (theorem1.cpp) reads, so
  // that unit needs law.hpp only, not the integrators and the saturation.
  ClikLaw& law_on_path(const RowMatrix& x_d, const RowMatrix& dx_d);

  std::unique_ptr<State> state_;
};

// The law (8)-(9) of a task and J# at the gain α [1/s] on `model`, one sample x_d, Δx_d at a time,
// with the numerics a Solver's step runs (solver.cpp): the tests' per-component oracle of the law
// (clik_pin._core.ClikLaw, held against clik_pin.reference.law.ClikLaw and finite differences).
class LawAtSample {
 public:
  LawAtSample(const CoreModel& model, std::shared_ptr<const Task> task, std::shared_ptr<const Inverse> inverse,
              double alpha);
  ~LawAtSample();
  LawAtSample(LawAtSample&&) noexcept;
  LawAtSample(const LawAtSample&) = delete;
  LawAtSample& operator=(const LawAtSample&) = delete;

  long evaluations() const;  // kinematics passes so far

  // Δθ(q) = J#(q)·(Δx_d + α(x_d ⊖ f(q))), (nv,), eq. (9), at x_d (value_size,), Δx_d (dim,); with a
  // velocity box [lower, upper] ((nv,) each; both empty for none) saturated into it by SNS, as a
  // step with joint limits saturates it (saturated.hpp).
  Vector velocity(const Vector& q, const Vector& x_d, const Vector& dx_d, const Vector& lower, const Vector& upper);
  // ∂Δθ/∂θ there, (nv, nv): eq. (26) (exact) or −αJ#J (not); with a box, the saturated law's, its
  // held set fixed.
  Matrix velocity_jacobian(const Vector& q, const Vector& x_d, const Vector& dx_d, bool exact, const Vector& lower,
                           const Vector& upper);

  struct State;  // solver.cpp

 private:
  std::unique_ptr<State> state_;
};

// The SNS saturation of J·Δθ = s·t, J (m, nv), t (m,), in the velocity box [lower, upper] (nv,)
// with J# `inverse` (saturation.hpp, Flacco et al. 2015, Alg. 1), as a step with joint limits
// runs it: (Δθ (nv,), held coordinates (nv,), the task scale s, the critical coordinate or −1).
std::tuple<Vector, ByteVector, double, int> sns_saturation(const Matrix& jacobian, const Vector& task_vector,
                                                           const Vector& lower, const Vector& upper,
                                                           const Inverse& inverse);

// The verdict (status.assess) compares σ_min/σ_max of J only against thresholds at or below this
// one (status.NEAR_SINGULAR, status.STRETCHED; tests/test_constants.py holds them to it).
constexpr double EXACT_MEASURE_BELOW = 0.05;

// The σ_min/σ_max of J (dim, nv) a run records at θ[k] for its verdict (solver.cpp): NaN for a
// non-finite J, 0 for J = 0; where a cheap certified lower bound (from J·Jᵀ: λ_min ≥ 1/tr((JJᵀ)⁻¹),
// λ_max ≤ min(tr JJᵀ, ‖JJᵀ‖∞)) is at least EXACT_MEASURE_BELOW, that bound; else the value itself,
// as status.relative_singular_measures (numpy's SVD) gives it, to 1e-12.
double recorded_singular_measure(const Matrix& jacobian);

// The bench's floor (solver.cpp): N steps of explicit Euler on a 3D position task with the bare
// Pinocchio calls (frame Jacobian, solve JJᵀ w = t, Δθ = Jᵀw, integrate), nothing else.
Vector bare_position_loop(const CoreModel& model, long frame_id, const Vector& q0, const RowMatrix& x_d,
                          const RowMatrix& dx_d, double alpha, double dt);

}  // namespace clik
