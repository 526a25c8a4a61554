// bare_position_loop (solver.hpp): the bench's floor, the bare Pinocchio calls of an explicit
// Euler CLIK step on a position task, eqs. (5) and (7), and nothing else.
#include "clik_core/common.hpp"
#include "clik_core/solver.hpp"

namespace clik {

Vector bare_position_loop(const CoreModel& core_model, long frame_id, const Vector& q0, const RowMatrix& x_d,
                          const RowMatrix& dx_d, double alpha, double dt) {
  const Model& model = *core_model.model;
  if (frame_id < 0 || frame_id >= static_cast<long>(model.nframes) || q0.size() != model.nq || x_d.cols() != 3 ||
      dx_d.cols() != 3 || dx_d.rows() != x_d.rows())
    throw InvalidArgument("bare_position_loop needs a frame of the model, q0 (nq,) and a 3-D path");
  Data data(model);
  Matrix6x jacobian = Matrix6x::Zero(6, model.nv);
  Vector q = q0;
  for (Eigen::Index k = 0; k + 1 < x_d.rows(); ++k) {
    pinocchio::computeFrameJacobian(model, data, q, static_cast<pinocchio::FrameIndex>(frame_id),
                                    pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
    const auto linear = jacobian.topRows<3>();
    const Eigen::Vector3d t =
        dx_d.row(k).transpose() + alpha * (x_d.row(k).transpose() - data.oMf[frame_id].translation());
    const Eigen::Vector3d w = (linear * linear.transpose()).ldlt().solve(t);
    const Vector dq = dt * (linear.transpose() * w);  // evaluated once (integrate reads it per joint)
    q = pinocchio::integrate(model, q, dq);
  }
  return q;
}

}  // namespace clik
