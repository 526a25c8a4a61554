// Solver::bound_along (solver.hpp): Theorem 1's quantities along a run (theorem1.hpp).
#include "clik_core/solver_state.hpp"
#include "clik_core/theorem1.hpp"

namespace clik {

RunBound Solver::bound_along(const RowMatrix& q, const RowMatrix& x_d, const RowMatrix& dx_d) {
  if (q.cols() != state_->model->nq || q.rows() < 1 || q.rows() > x_d.rows()) throw BadInput("bad trajectory");
  state_->set_path(x_d, dx_d);
  return run_bound(state_->law, q);
}

}  // namespace clik
