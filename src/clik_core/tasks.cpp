// The tasks' kinematics, errors and derivatives (tasks.hpp), compiled once.
#include "clik_core/tasks.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>

namespace clik {

Task::Task(TaskKind kind_, pinocchio::FrameIndex frame_id_, const std::vector<Eigen::Index>& mask_rows, int nv,
           pinocchio::FrameIndex reference_id_)
    : kind(kind_), frame_id(frame_id_), reference_id(reference_id_), frame_jacobian(Matrix6x::Zero(6, nv)) {
  switch (kind) {
    case TaskKind::position: inner_dim = 3; value_size = 3; break;
    case TaskKind::orientation: inner_dim = 3; value_size = 4; break;
    case TaskKind::pose: inner_dim = 6; value_size = 7; break;
    case TaskKind::planar_position: inner_dim = 2; value_size = 2; break;
    case TaskKind::planar_pose: inner_dim = 3; value_size = 3; break;
    case TaskKind::center_of_mass: inner_dim = 3; value_size = 3; break;
    case TaskKind::relative_position: inner_dim = 3; value_size = 3; break;
    case TaskKind::relative_pose: inner_dim = 6; value_size = 7; break;
    case TaskKind::stack: throw InvalidArgument("a stack is built from its tasks");
    case TaskKind::external: throw InvalidArgument("an external task is built with its function and size");
  }
  if (kind == TaskKind::relative_position || kind == TaskKind::relative_pose)
    reference_jacobian = Matrix6x::Zero(6, nv);
  rows = mask_rows;
  if (rows.empty())
    for (Eigen::Index i = 0; i < inner_dim; ++i) rows.push_back(i);
}

Task::Task(std::shared_ptr<ExternalTask> function, Eigen::Index values, Eigen::Index size, int nv)
    : kind(TaskKind::external), frame_id(0), inner_dim(size), value_size(values),
      frame_jacobian(Matrix6x::Zero(6, nv)), external(std::move(function)) {
  if (!external || size < 1 || values < 1)
    throw InvalidArgument("an external task needs its function, a value width >= 1 and a dim >= 1");
  if (values != size && !external->own_group())
    throw InvalidArgument("a vector task's value width must equal its dim");
  for (Eigen::Index i = 0; i < size; ++i) rows.push_back(i);
}

Task::Task(std::vector<Task> tasks, int nv)
    : kind(TaskKind::stack), frame_id(0), inner_dim(0), value_size(0), frame_jacobian(Matrix6x::Zero(6, 0)),
      members(std::move(tasks)) {
  if (members.empty()) throw InvalidArgument("a stack needs at least one task");
  frame_id = members.front().frame_id;
  for (const Task& member : members) {
    if (member.kind == TaskKind::stack) throw InvalidArgument("a stack's task cannot be a stack");
    value_offsets.push_back(value_size);
    row_offsets.push_back(inner_dim);
    value_size += member.value_size;
    inner_dim += member.dim();
    member_x.emplace_back(member.value_size);
    member_jacobian.emplace_back(Matrix::Zero(member.dim(), nv));
  }
  for (Eigen::Index i = 0; i < inner_dim; ++i) rows.push_back(i);
}

void Task::kinematics(const Model& model, Data& data, const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian,
                    bool joints_done) {
  // columns outside the frame's support stay zero from the constructor
  Matrix& inner = masked() ? inner_jacobian : jacobian;
  switch (kind) {
    case TaskKind::position:
    case TaskKind::planar_position:
    case TaskKind::planar_pose: {
      if (joints_done) {
        pinocchio::updateFramePlacement(model, data, frame_id);
        pinocchio::getFrameJacobian(model, data, frame_id, pinocchio::LOCAL_WORLD_ALIGNED, frame_jacobian);
      } else {
        pinocchio::computeFrameJacobian(model, data, q, frame_id, pinocchio::LOCAL_WORLD_ALIGNED, frame_jacobian);
      }
      const pinocchio::SE3& placement = data.oMf[frame_id];
      if (kind == TaskKind::position) {
        x = placement.translation();
        inner = frame_jacobian.topRows<3>();
      } else if (kind == TaskKind::planar_position) {
        x = placement.translation().head<2>();
        inner = frame_jacobian.topRows<2>();
      } else {
        // yaw = atan2(R10, R00); d(yaw)/dt = ω_z − r_z (r_x ω_x + r_y ω_y)/(r_x² + r_y²)
        const double rx = placement.rotation()(0, 0), ry = placement.rotation()(1, 0), rz = placement.rotation()(2, 0);
        const double planar_norm2 = rx * rx + ry * ry;
        inner.resize(3, frame_jacobian.cols());
        inner.topRows<2>() = frame_jacobian.topRows<2>();
        inner.row(2) = frame_jacobian.row(5) - rz * (rx * frame_jacobian.row(3) + ry * frame_jacobian.row(4)) / planar_norm2;
        x.resize(3);
        x << placement.translation()[0], placement.translation()[1], std::atan2(ry, rx);
      }
      break;
    }
    case TaskKind::center_of_mass:  // world position of the centre of mass and its Jacobian
      if (joints_done)
        pinocchio::jacobianCenterOfMass(model, data, false);
      else
        pinocchio::jacobianCenterOfMass(model, data, q, false);
      x = data.com[0];
      inner = data.Jcom;
      break;
    case TaskKind::relative_position:
    case TaskKind::relative_pose: {
      // M = ᴼM_B⁻¹·ᴼM_A; its LOCAL velocity is V_A − Ad(M⁻¹)·V_B, and d(p_M)/dt = R_M·v_local
      if (!joints_done) pinocchio::computeJointJacobians(model, data, q);
      const pinocchio::SE3& placement = pinocchio::updateFramePlacement(model, data, frame_id);
      const pinocchio::SE3& reference = pinocchio::updateFramePlacement(model, data, reference_id);
      pinocchio::getFrameJacobian(model, data, frame_id, pinocchio::LOCAL, frame_jacobian);
      pinocchio::getFrameJacobian(model, data, reference_id, pinocchio::LOCAL, reference_jacobian);
      const pinocchio::SE3 relative = reference.actInv(placement);
      const Matrix6x local = frame_jacobian - relative.inverse().toActionMatrix() * reference_jacobian;
      if (kind == TaskKind::relative_pose) {
        x = se3_to_pose(relative);
        inner = local;
      } else {
        x = relative.translation();
        inner = relative.rotation() * local.topRows<3>();
      }
      break;
    }
    case TaskKind::stack: {
      x.resize(value_size);
      jacobian.resize(dim(), model.nv);
      const bool shared = members.size() > 1;  // one joint pass for all (one task: its own, bit for bit)
      if (shared) pinocchio::computeJointJacobians(model, data, q);
      for (std::size_t i = 0; i < members.size(); ++i) {
        members[i].kinematics(model, data, q, member_x[i], member_jacobian[i], shared);
        x.segment(value_offsets[i], members[i].value_size) = member_x[i];
        jacobian.middleRows(row_offsets[i], members[i].dim()) = member_jacobian[i];
      }
      return;
    }
    case TaskKind::external:
      external->kinematics(q, x, inner);
      if (x.size() != value_size || inner.rows() != inner_dim || inner.cols() != model.nv)
        throw InvalidArgument("an external task's kinematics must give x (" + std::to_string(value_size) +
                              ",) and J (" + std::to_string(inner_dim) + ", " + std::to_string(model.nv) + ")");
      break;
    case TaskKind::orientation:
    case TaskKind::pose: {
      // tasks.base.local_frame_kinematics: joint pass, frame placement, LOCAL frame Jacobian
      if (!joints_done) pinocchio::computeJointJacobians(model, data, q);
      const pinocchio::SE3& placement = pinocchio::updateFramePlacement(model, data, frame_id);
      pinocchio::getFrameJacobian(model, data, frame_id, pinocchio::LOCAL, frame_jacobian);
      if (kind == TaskKind::orientation) {
        x = rotation_to_quaternion(placement.rotation());
        inner = frame_jacobian.bottomRows<3>();
      } else {
        x = se3_to_pose(placement);
        inner = frame_jacobian;
      }
      break;
    }
  }
  if (!masked()) return;
  jacobian.resize(dim(), inner.cols());
  for (Eigen::Index i = 0; i < dim(); ++i) jacobian.row(i) = inner.row(rows[i]);
}

void Task::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) const {
  if (kind == TaskKind::stack) {
    out.resize(dim());
    Vector part;
    for (std::size_t i = 0; i < members.size(); ++i) {
      const Task& member = members[i];
      member.error(x_d.segment(value_offsets[i], member.value_size), x.segment(value_offsets[i], member.value_size),
                   part);
      out.segment(row_offsets[i], member.dim()) = part;
    }
    return;
  }
  if (!masked()) {
    full_error(x_d, x, out);
    return;
  }
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1> full;
  full_error(x_d, x, full);
  out.resize(dim());
  for (Eigen::Index i = 0; i < dim(); ++i) out[i] = full[rows[i]];
}

Vector Task::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x) const {
  Vector out;
  error(x_d, x, out);
  return out;
}

bool Task::value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const {
  const bool pose = kind == TaskKind::pose && m.rows() == 4 && m.cols() == 4;
  const bool rotation_only = kind == TaskKind::orientation && m.rows() == 3 && m.cols() == 3;
  if (!(pose || rotation_only)) return false;
  if (pose) {
    const double last_row[4] = {0.0, 0.0, 0.0, 1.0};
    for (int c = 0; c < 4; ++c)
      if (!(std::abs(m(3, c) - last_row[c]) <= 1e-8 + 1e-5 * std::abs(last_row[c]))) return false;
  }
  const Eigen::Matrix3d rotation = m.topLeftCorner<3, 3>();
  if (!rotation.allFinite() || !((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() <= tolerance) ||
      !(rotation.determinant() > 0.0))
    return false;
  Eigen::Vector4d coeffs = Eigen::Quaterniond(rotation).coeffs();
  coeffs /= coeffs.norm();
  if (coeffs[3] < 0) coeffs = -coeffs;
  out.resize(value_size);
  if (pose) {
    out.head<3>() = m.topRightCorner<3, 1>();
    out.tail<4>() = coeffs;
  } else {
    out = coeffs;
  }
  return true;
}

Vector Task::integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const {
  if (kind == TaskKind::stack) {
    Vector out(value_size);
    for (std::size_t i = 0; i < members.size(); ++i)
      out.segment(value_offsets[i], members[i].value_size) =
          members[i].integrate(x.segment(value_offsets[i], members[i].value_size),
                               v.segment(row_offsets[i], members[i].dim()));
    return out;
  }
  Vector full = Vector::Zero(inner_dim);
  for (Eigen::Index i = 0; i < dim(); ++i) full[rows[i]] = v[i];
  switch (kind) {
    case TaskKind::position:
    case TaskKind::planar_position:
    case TaskKind::center_of_mass:
    case TaskKind::relative_position: return x + full;
    case TaskKind::stack: return x;  // above
    case TaskKind::external: {
      if (!external->own_group()) return x + full;
      Vector out = external->integrate(x, full);
      if (out.size() != value_size)
        throw InvalidArgument("a user task's integrate(x, v) must return shape (" + std::to_string(value_size) +
                              ",), got (" + std::to_string(out.size()) + ",)");
      return out;
    }
    case TaskKind::planar_pose: {
      Vector out = x + full;
      out[2] = wrap_angle(out[2]);
      return out;
    }
    case TaskKind::orientation:
      return rotation_to_quaternion(quaternion_to_rotation(x) * pinocchio::exp3(Eigen::Vector3d(full)));
    case TaskKind::pose:
    case TaskKind::relative_pose:
      return se3_to_pose(pose_to_se3(x) * pinocchio::exp6(pinocchio::Motion(Eigen::Matrix<double, 6, 1>(full))));
  }
  return x;
}

Matrix Task::error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                          const Matrix& jacobian) const {
  if (kind == TaskKind::stack) {
    Matrix out(dim(), jacobian.cols());
    for (std::size_t i = 0; i < members.size(); ++i) {
      const Task& member = members[i];
      out.middleRows(row_offsets[i], member.dim()) =
          member.error_jacobian(x_d.segment(value_offsets[i], member.value_size),
                                x.segment(value_offsets[i], member.value_size),
                                Matrix(jacobian.middleRows(row_offsets[i], member.dim())));
    }
    return out;
  }
  if (kind == TaskKind::external && external->own_group()) {
    Matrix out = external->error_jacobian(x_d, x, jacobian);
    if (out.rows() != dim() || out.cols() != jacobian.cols())
      throw InvalidArgument("a user task's error_jacobian(x_d, x, J) must return shape (" + std::to_string(dim()) +
                            ", " + std::to_string(jacobian.cols()) + ")");
    return out;
  }
  if (kind == TaskKind::orientation || kind == TaskKind::pose || kind == TaskKind::relative_pose) {
    if (masked()) throw InvalidArgument("the error Jacobian of a masked task needs the full inner Jacobian");
    if (kind == TaskKind::orientation) {
      const Eigen::Matrix3d relative = quaternion_to_rotation(x).transpose() * quaternion_to_rotation(x_d);
      Eigen::Matrix3d jlog;
      pinocchio::Jlog3(relative, jlog);
      const Eigen::Matrix3d weighted = Eigen::Matrix3d(-jlog) * relative.transpose();
      return weighted * jacobian;
    }
    const pinocchio::SE3 relative = pose_to_se3(x).actInv(pose_to_se3(x_d));
    Eigen::Matrix<double, 6, 6> jlog;
    pinocchio::Jlog6(relative, jlog);
    const Eigen::Matrix<double, 6, 6> weighted =
        Eigen::Matrix<double, 6, 6>(-jlog) * relative.inverse().toActionMatrix();
    return weighted * jacobian;
  }
  return -jacobian;
}

std::vector<Matrix> Task::jacobian_derivatives(const Model& model, Data& data, const Eigen::Ref<const Vector>& q) const {
  if (kind == TaskKind::stack) {
    const int nv = model.nv;
    std::vector<Matrix> out(nv, Matrix(dim(), nv));
    for (std::size_t m = 0; m < members.size(); ++m) {
      const std::vector<Matrix> part = members[m].jacobian_derivatives(model, data, q);
      for (int i = 0; i < nv; ++i) out[i].middleRows(row_offsets[m], members[m].dim()) = part[i];
    }
    return out;
  }
  if (kind == TaskKind::planar_position || kind == TaskKind::planar_pose)
    throw InvalidArgument("the planar tasks do not provide Jacobian derivatives");
  if (kind == TaskKind::center_of_mass) return select_rows(center_of_mass_derivatives(model, data, q));
  if (kind == TaskKind::relative_position || kind == TaskKind::relative_pose)
    return select_rows(relative_derivatives(model, data, q));
  if (kind == TaskKind::external) {
    if (!external->has_derivatives()) throw InvalidArgument("the user's task does not provide Jacobian derivatives");
    std::vector<Matrix> out = external->jacobian_derivatives(q);
    bool valid = static_cast<int>(out.size()) == model.nv;
    for (const Matrix& derivative : out) valid = valid && derivative.rows() == dim() && derivative.cols() == model.nv;
    if (!valid)
      throw InvalidArgument("a user task's jacobian_derivatives(data, q) must return shape (" +
                            std::to_string(model.nv) + ", " + std::to_string(dim()) + ", " +
                            std::to_string(model.nv) + ")");
    return out;
  }
  const pinocchio::ReferenceFrame reference =
      kind == TaskKind::position ? pinocchio::LOCAL_WORLD_ALIGNED : pinocchio::LOCAL;
  const Eigen::Index offset = kind == TaskKind::orientation ? 3 : 0;
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::updateFramePlacements(model, data);
  pinocchio::computeJointKinematicHessians(model, data, q);
  const int nv = model.nv;
  pinocchio::Tensor<double, 3> hessian(6, nv, nv);
  hessian.setZero();
  pinocchio::getFrameKinematicHessian(model, data, frame_id, reference, hessian);
  std::vector<Matrix> out(nv, Matrix(dim(), nv));
  for (int i = 0; i < nv; ++i)
    for (Eigen::Index r = 0; r < dim(); ++r)
      for (int c = 0; c < nv; ++c) out[i](r, c) = hessian(offset + rows[r], c, i);
  return out;
}

std::vector<Matrix> Task::select_rows(std::vector<Matrix> out) const {
  if (!masked()) return out;
  for (Matrix& derivative : out) {
    Matrix kept(dim(), derivative.cols());
    for (Eigen::Index r = 0; r < dim(); ++r) kept.row(r) = derivative.row(rows[r]);
    derivative = kept;
  }
  return out;
}

std::vector<Matrix> Task::center_of_mass_derivatives(const Model& model, Data& data, const Eigen::Ref<const Vector>& q) {
  const int nv = model.nv;
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::computeJointKinematicHessians(model, data, q);
  double total = 0.0;
  for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j)
    total += model.inertias[j].mass();
  std::vector<Matrix> out(nv, Matrix::Zero(3, nv));
  pinocchio::Tensor<double, 3> hessian(6, nv, nv);
  Matrix6x joint(6, nv);
  Matrix d_linear(3, nv), d_angular(3, nv);
  for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(model.njoints); ++j) {
    const double mass = model.inertias[j].mass();
    if (mass == 0.0) continue;
    hessian.setZero();
    joint.setZero();
    pinocchio::getJointKinematicHessian(model, data, j, pinocchio::LOCAL_WORLD_ALIGNED, hessian);
    pinocchio::getJointJacobian(model, data, j, pinocchio::LOCAL_WORLD_ALIGNED, joint);
    const Eigen::Vector3d lever = data.oMi[j].rotation() * model.inertias[j].lever();
    const Eigen::Matrix3d lever_cross = pinocchio::skew(lever);
    for (int k = 0; k < nv; ++k) {
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < nv; ++c) {
          d_linear(r, c) = hessian(r, c, k);
          d_angular(r, c) = hessian(3 + r, c, k);
        }
      const Eigen::Vector3d moved = Eigen::Vector3d(joint.col(k).tail<3>()).cross(lever);
      out[k] += (mass / total) *
                (d_linear - pinocchio::skew(moved) * joint.bottomRows<3>() - lever_cross * d_angular);
    }
  }
  return out;
}

std::vector<Matrix> Task::relative_derivatives(const Model& model, Data& data, const Eigen::Ref<const Vector>& q) const {
  const int nv = model.nv;
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::updateFramePlacements(model, data);
  pinocchio::computeJointKinematicHessians(model, data, q);
  const pinocchio::SE3 relative = data.oMf[reference_id].actInv(data.oMf[frame_id]);
  Matrix6x jacobian_a = Matrix6x::Zero(6, nv), jacobian_b = Matrix6x::Zero(6, nv);
  pinocchio::getFrameJacobian(model, data, frame_id, pinocchio::LOCAL, jacobian_a);
  pinocchio::getFrameJacobian(model, data, reference_id, pinocchio::LOCAL, jacobian_b);
  pinocchio::Tensor<double, 3> hessian_a(6, nv, nv), hessian_b(6, nv, nv);
  hessian_a.setZero();
  hessian_b.setZero();
  pinocchio::getFrameKinematicHessian(model, data, frame_id, pinocchio::LOCAL, hessian_a);
  pinocchio::getFrameKinematicHessian(model, data, reference_id, pinocchio::LOCAL, hessian_b);
  const Eigen::Matrix<double, 6, 6> inverse_action = relative.inverse().toActionMatrix();
  const Eigen::Matrix<double, 6, 6> action = relative.toActionMatrix();
  const Matrix6x local = jacobian_a - inverse_action * jacobian_b;
  std::vector<Matrix> out(nv);
  Matrix6x d_a(6, nv), d_b(6, nv);
  for (int k = 0; k < nv; ++k) {
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < nv; ++c) {
        d_a(r, c) = hessian_a(r, c, k);
        d_b(r, c) = hessian_b(r, c, k);
      }
    const Eigen::Matrix<double, 6, 1> u = jacobian_b.col(k) - action * jacobian_a.col(k);
    const Eigen::Matrix<double, 6, 6> u_cross = pinocchio::Motion(u).toActionMatrix();
    const Matrix6x d_local = d_a - inverse_action * (u_cross * jacobian_b + d_b);
    if (kind == TaskKind::relative_pose) {
      out[k] = d_local;
    } else {
      const Eigen::Vector3d omega = local.col(k).tail<3>();
      out[k] = relative.rotation() * (pinocchio::skew(omega) * local.topRows<3>() + d_local.topRows<3>());
    }
  }
  return out;
}

template <typename Out>
void Task::full_error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Out& full) const {
  switch (kind) {
    case TaskKind::position:
    case TaskKind::planar_position:
    case TaskKind::center_of_mass:
    case TaskKind::relative_position: full = x_d - x; break;
    case TaskKind::stack: break;  // error() composes a stack's
    case TaskKind::external: {
      if (!external->own_group()) {
        full = x_d - x;
        break;
      }
      Vector out;
      external->error(x_d, x, out);
      if (out.size() != inner_dim)
        throw InvalidArgument("a user task's error(x_d, x) must return shape (" + std::to_string(inner_dim) +
                              ",), got (" + std::to_string(out.size()) + ",)");
      full = out;
      break;
    }
    case TaskKind::planar_pose:
      full = x_d - x;
      full[2] = wrap_angle(full[2]);
      break;
    case TaskKind::orientation:  // Log(Rᵀ R_d)
      full = pinocchio::log3(Eigen::Matrix3d(quaternion_to_rotation(x).transpose() * quaternion_to_rotation(x_d)));
      break;
    case TaskKind::pose:  // log6(M⁻¹ M_d)
    case TaskKind::relative_pose:
      full = pinocchio::log6(pose_to_se3(x).actInv(pose_to_se3(x_d))).toVector();
      break;
  }
}

}  // namespace clik
