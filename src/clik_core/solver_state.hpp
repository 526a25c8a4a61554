// The numerics of a Solver (solver.hpp): task, inverse, law, space, integrator and, with joint
// limits kept by the step, the saturated law and its integrator. Only solver.cpp and
// theorem1.cpp include this header.
#pragma once

#include "clik_core/simulate.hpp"
#include "clik_core/solver.hpp"

namespace clik {

struct Solver::State {
  std::shared_ptr<const Model> model;
  ClikLaw law;
  Space space;
  Integrator<ClikLaw> integrator;
  std::unique_ptr<SaturatedLaw> saturated_law;
  std::unique_ptr<SaturatingIntegrator> saturating;
  Vector q_buffer;
  // What the solver was built from, to notice when the caller changes its (borrowed) model.
  int nq, nv, njoints, nframes;
  Vector lower, upper, lower_velocity, upper_velocity;
  double rotation_tolerance;

  State(std::shared_ptr<const Model> model_, const SolverConfig& config);

  // The law's path: x_d (N+1, value_size), Δx_d (N+1, dim), or BadInput.
  void set_path(const RowMatrix& x_d, const RowMatrix& dx_d);

  // ModelChanged if the model's structure or limits differ from those the solver was built from.
  void check_model() const;
};

}  // namespace clik
