// Solver::bound_along (solver.hpp): Theorem 1's quantities along a run (theorem1.hpp). This unit
// sees the law alone (law.hpp), not the integrators, the solvers and the saturation.
#include "clik_core/solver.hpp"
#include "clik_core/theorem1.hpp"

namespace clik {

RunBound Solver::bound_along(const RowMatrix& q, const RowMatrix& x_d, const RowMatrix& dx_d) {
  if (q.cols() != nq() || q.rows() < 1 || q.rows() > x_d.rows()) throw BadInput("bad trajectory");
  return run_bound(law_on_path(x_d, dx_d), q);
}

}  // namespace clik
