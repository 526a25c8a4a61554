// The task kinds (one class each, as the Python classes of clik_pin.tasks) and the mask and stack
// every kind shares (tasks.hpp), compiled once.
#include "clik_core/tasks.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics-derivatives.hpp>

namespace clik {

std::vector<Matrix> TaskFunction::jacobian_derivatives(const Model& /*model*/, Data& /*data*/,
                                                       const Vector& /*q*/) const {
  throw InvalidArgument("this task does not provide Jacobian derivatives");
}

namespace {

// Python's a % b for floats (sign of b), used by wrap_angle.
double python_mod(double a, double b) {
  double mod = std::fmod(a, b);
  if (mod != 0.0 && ((b < 0) != (mod < 0))) mod += b;
  return mod;
}

// Angle wrapped to [−π, π) (clik_pin.tasks.planar.wrap_angle).
double wrap_angle(double angle) { return python_mod(angle + M_PI, 2.0 * M_PI) - M_PI; }

// Unit quaternion (qx, qy, qz, qw) of a rotation, qw ≥ 0 (tasks.orientation.rotation_to_quaternion).
Eigen::Vector4d rotation_to_quaternion(const Eigen::Matrix3d& rotation) {
  Eigen::Vector4d coeffs = Eigen::Quaterniond(rotation).coeffs();
  return coeffs[3] < 0 ? Eigen::Vector4d(-coeffs) : coeffs;
}

// Rotation of a stored quaternion (x, y, z, w), normalised first (tasks.orientation.quaternion_to_rotation).
Eigen::Matrix3d quaternion_to_rotation(const Eigen::Ref<const Vector>& x) {
  Eigen::Quaterniond quaternion(x[3], x[0], x[1], x[2]);
  quaternion.normalize();
  return quaternion.toRotationMatrix();
}

// SE3 of a stored pose (x, y, z, qx, qy, qz, qw), quaternion normalised (tasks.pose.pose_to_se3).
pinocchio::SE3 pose_to_se3(const Eigen::Ref<const Vector>& x) {
  Eigen::Vector4d coeffs = x.segment<4>(3);
  coeffs /= coeffs.norm();
  Eigen::Quaterniond quaternion(coeffs[3], coeffs[0], coeffs[1], coeffs[2]);
  return pinocchio::SE3(quaternion.matrix(), x.head<3>());
}

// (x, y, z, qx, qy, qz, qw) of a placement, qw ≥ 0 (tasks.pose.se3_to_pose).
Vector se3_to_pose(const pinocchio::SE3& placement) {
  Vector x(7);
  x.head<3>() = placement.translation();
  x.tail<4>() = Eigen::Quaterniond(placement.rotation()).coeffs();
  if (x[6] < 0) x.tail<4>() = -x.tail<4>();
  return x;
}

// The frame Jacobian in `reference` of frame A (and its placement in data.oMf): one
// computeFrameJacobian at q (a pass over A's supporting joints only), or from the joint pass
// already in `data` (clik_pin.reference.tasks: joint Jacobians, frame placement, frame Jacobian).
void frame_pass(const Model& model, Data& data, const Vector& q, pinocchio::FrameIndex frame,
                pinocchio::ReferenceFrame reference, bool joints_done, Matrix6x& jacobian) {
  if (joints_done) {
    pinocchio::updateFramePlacement(model, data, frame);
    pinocchio::getFrameJacobian(model, data, frame, reference, jacobian);
  } else {
    pinocchio::computeFrameJacobian(model, data, q, frame, reference, jacobian);
    // in LOCAL it runs backwards from A's joint and leaves A's world placement in iMf of the universe
    if (reference == pinocchio::LOCAL) data.oMf[frame] = data.iMf[0];
  }
}

// ∂J/∂θ_i of the rows [offset, offset + dim) of frame `frame`'s Jacobian in `reference`
// (clik_pin.reference.hessian): Pinocchio's kinematic Hessian, one pass at q.
std::vector<Matrix> frame_derivatives(const Model& model, Data& data, const Vector& q,
                                      pinocchio::FrameIndex frame, pinocchio::ReferenceFrame reference,
                                      Eigen::Index offset, Eigen::Index dim) {
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::updateFramePlacements(model, data);
  pinocchio::computeJointKinematicHessians(model, data, q);
  const int nv = model.nv;
  pinocchio::Tensor<double, 3> hessian(6, nv, nv);
  hessian.setZero();
  pinocchio::getFrameKinematicHessian(model, data, frame, reference, hessian);
  std::vector<Matrix> out(nv, Matrix(dim, nv));
  for (int i = 0; i < nv; ++i)
    for (Eigen::Index r = 0; r < dim; ++r)
      for (int c = 0; c < nv; ++c) out[i](r, c) = hessian(offset + r, c, i);
  return out;
}

// The Lie-group maps of orientation and pose values, eq. (8): ⊖ = Log(Rᵀ R_d), log6(M⁻¹ M_d); ⊕
// through exp3 and exp6; E = −Jlog3(E)·Eᵀ·J and −Jlog6(E)·Ad(E⁻¹)·J.
Vector orientation_error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x) {
  return pinocchio::log3(Eigen::Matrix3d(quaternion_to_rotation(x).transpose() * quaternion_to_rotation(x_d)));
}

Matrix orientation_error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                                  const Matrix& jacobian) {
  const Eigen::Matrix3d relative = quaternion_to_rotation(x).transpose() * quaternion_to_rotation(x_d);
  // zeroed first: Jlog3 fills it through a const reference (PINOCCHIO_EIGEN_CONST_CAST), which
  // GCC's -Wmaybe-uninitialized cannot follow
  Eigen::Matrix3d jlog = Eigen::Matrix3d::Zero();
  pinocchio::Jlog3(relative, jlog);
  const Eigen::Matrix3d weighted = Eigen::Matrix3d(-jlog) * relative.transpose();
  return weighted * jacobian;
}

Vector pose_error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x) {
  return pinocchio::log6(pose_to_se3(x).actInv(pose_to_se3(x_d))).toVector();
}

Vector pose_integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) {
  return se3_to_pose(pose_to_se3(x) * pinocchio::exp6(pinocchio::Motion(Eigen::Matrix<double, 6, 1>(v))));
}

Matrix pose_error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                           const Matrix& jacobian) {
  const pinocchio::SE3 relative = pose_to_se3(x).actInv(pose_to_se3(x_d));
  Eigen::Matrix<double, 6, 6> jlog = Eigen::Matrix<double, 6, 6>::Zero();  // as jlog above
  pinocchio::Jlog6(relative, jlog);
  const Eigen::Matrix<double, 6, 6> weighted = Eigen::Matrix<double, 6, 6>(-jlog) * relative.inverse().toActionMatrix();
  return weighted * jacobian;
}

// A 4×4 pose (pose = true) or 3×3 rotation as (x, y, z, qx, qy, qz, qw) or (qx, qy, qz, qw), qw ≥ 0
// (clik_pin.poses.task_value); false if it is not one (RᵀR = I within `tolerance`, det R > 0,
// last row 0 0 0 1 as numpy.allclose has it).
bool pose_from_matrix(const Eigen::Ref<const Matrix>& m, bool pose, double tolerance, Vector& out) {
  if (pose) {
    if (m.rows() != 4 || m.cols() != 4) return false;
    const double last_row[4] = {0.0, 0.0, 0.0, 1.0};
    for (int c = 0; c < 4; ++c)
      if (!(std::abs(m(3, c) - last_row[c]) <= 1e-8 + 1e-5 * std::abs(last_row[c]))) return false;
  } else if (m.rows() != 3 || m.cols() != 3) {
    return false;
  }
  const Eigen::Matrix3d rotation = m.topLeftCorner<3, 3>();
  if (!rotation.allFinite() || !((rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).norm() <= tolerance) ||
      !(rotation.determinant() > 0.0))
    return false;
  Eigen::Vector4d coeffs = Eigen::Quaterniond(rotation).coeffs();
  coeffs /= coeffs.norm();
  if (coeffs[3] < 0) coeffs = -coeffs;
  out.resize(pose ? 7 : 4);
  if (pose) {
    out.head<3>() = m.topRightCorner<3, 1>();
    out.tail<4>() = coeffs;
  } else {
    out = coeffs;
  }
  return true;
}

// A task of the user's, called back (external.hpp): f and J, and ⊖, ⊕ and E on a Lie group of
// its own; what it returns is checked against its sizes here.
class ExternalTaskFunction final : public TaskFunction {
 public:
  ExternalTaskFunction(std::shared_ptr<ExternalTask> function, Eigen::Index values, Eigen::Index size)
      : TaskFunction(size, values), external_(std::move(function)) {}
  const char* kind() const override { return "external"; }
  void kinematics(const Model& model, Data& /*data*/, const Vector& q, TaskWorkspace& /*work*/,
                  Vector& x, Matrix& jacobian, bool /*joints_done*/) const override {
    external_->kinematics(q, x, jacobian);
    if (x.size() != value_size() || jacobian.rows() != dim() || jacobian.cols() != model.nv)
      throw InvalidArgument("an external task's kinematics must give x (" + std::to_string(value_size()) +
                            ",) and J (" + std::to_string(dim()) + ", " + std::to_string(model.nv) + ")");
  }
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
             Eigen::Ref<Vector> error) const override {
    if (!external_->own_group()) {
      error = x_d - x;
      return;
    }
    Vector out;
    external_->error(x_d, x, out);
    if (out.size() != dim())
      throw InvalidArgument("a user task's error(x_d, x) must return shape (" + std::to_string(dim()) + ",), got (" +
                            std::to_string(out.size()) + ",)");
    error = out;
  }
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const override {
    if (!external_->own_group()) return x + v;
    Vector out = external_->integrate(x, v);
    if (out.size() != value_size())
      throw InvalidArgument("a user task's integrate(x, v) must return shape (" + std::to_string(value_size()) +
                            ",), got (" + std::to_string(out.size()) + ",)");
    return out;
  }
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) const override {
    if (!external_->own_group()) return -jacobian;
    Matrix out = external_->error_jacobian(x_d, x, jacobian);
    if (out.rows() != dim() || out.cols() != jacobian.cols())
      throw InvalidArgument("a user task's error_jacobian(x_d, x, J) must return shape (" + std::to_string(dim()) +
                            ", " + std::to_string(jacobian.cols()) + ")");
    return out;
  }
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& /*data*/,
                                           const Vector& q) const override {
    if (!external_->has_derivatives()) throw InvalidArgument("the user's task does not provide Jacobian derivatives");
    std::vector<Matrix> out = external_->jacobian_derivatives(q);
    bool valid = static_cast<int>(out.size()) == model.nv;
    for (const Matrix& derivative : out) valid = valid && derivative.rows() == dim() && derivative.cols() == model.nv;
    if (!valid)
      throw InvalidArgument("a user task's jacobian_derivatives(data, q) must return shape (" +
                            std::to_string(model.nv) + ", " + std::to_string(dim()) + ", " +
                            std::to_string(model.nv) + ")");
    return out;
  }

 private:
  std::shared_ptr<ExternalTask> external_;
};

// InvalidArgument unless `frame` is one of the model's frames.
void check_frame(const Model& model, pinocchio::FrameIndex frame, const char* what) {
  if (frame >= model.frames.size())
    throw InvalidArgument(std::string(what) + " id " + std::to_string(frame) + " is not in the model (it has " +
                          std::to_string(model.nframes) + " frames)");
}

}  // namespace

// The built-in kinds (tasks.hpp).

void OnFrame::check(const Model& model) const { check_frame(model, frame_, "frame"); }

void PositionTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                              Matrix& jacobian, bool joints_done) const {
  frame_pass(model, data, q, frame_, pinocchio::LOCAL_WORLD_ALIGNED, joints_done, work.frame_jacobian);
  x = data.oMf[frame_].translation();
  jacobian = work.frame_jacobian.topRows<3>();
}

std::vector<Matrix> PositionTask::jacobian_derivatives(const Model& model, Data& data, const Vector& q) const {
  return frame_derivatives(model, data, q, frame_, pinocchio::LOCAL_WORLD_ALIGNED, 0, 3);
}

std::vector<Matrix> OnPlane::jacobian_derivatives(const Model&, Data&, const Vector&) const {
  throw InvalidArgument("the planar tasks do not provide Jacobian derivatives");
}

void PlanarPositionTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work,
                                    Vector& x, Matrix& jacobian, bool joints_done) const {
  frame_pass(model, data, q, frame_, pinocchio::LOCAL_WORLD_ALIGNED, joints_done, work.frame_jacobian);
  x = data.oMf[frame_].translation().head<2>();
  jacobian = work.frame_jacobian.topRows<2>();
}

void PlanarPoseTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                                Matrix& jacobian, bool joints_done) const {
  frame_pass(model, data, q, frame_, pinocchio::LOCAL_WORLD_ALIGNED, joints_done, work.frame_jacobian);
  const pinocchio::SE3& placement = data.oMf[frame_];
  const Matrix6x& frame_jacobian = work.frame_jacobian;
  // yaw = atan2(R10, R00); d(yaw)/dt = ω_z − r_z (r_x ω_x + r_y ω_y)/(r_x² + r_y²)
  const double rx = placement.rotation()(0, 0), ry = placement.rotation()(1, 0), rz = placement.rotation()(2, 0);
  const double planar_norm2 = rx * rx + ry * ry;
  jacobian.resize(3, frame_jacobian.cols());
  jacobian.topRows<2>() = frame_jacobian.topRows<2>();
  jacobian.row(2) = frame_jacobian.row(5) - rz * (rx * frame_jacobian.row(3) + ry * frame_jacobian.row(4)) / planar_norm2;
  x.resize(3);
  x << placement.translation()[0], placement.translation()[1], std::atan2(ry, rx);
}

void PlanarPoseTask::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                           Eigen::Ref<Vector> error) const {
  error = x_d - x;
  error[2] = wrap_angle(error[2]);
}

Vector PlanarPoseTask::integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const {
  Vector out = x + v;
  out[2] = wrap_angle(out[2]);
  return out;
}

void OrientationTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                                 Matrix& jacobian, bool joints_done) const {
  frame_pass(model, data, q, frame_, pinocchio::LOCAL, joints_done, work.frame_jacobian);
  x = rotation_to_quaternion(data.oMf[frame_].rotation());
  jacobian = work.frame_jacobian.bottomRows<3>();
}

void OrientationTask::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                            Eigen::Ref<Vector> error) const {
  error = orientation_error(x_d, x);
}

Vector OrientationTask::integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const {
  return rotation_to_quaternion(quaternion_to_rotation(x) * pinocchio::exp3(Eigen::Vector3d(v)));
}

Matrix OrientationTask::error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                                       const Matrix& jacobian) const {
  return orientation_error_jacobian(x_d, x, jacobian);
}

std::vector<Matrix> OrientationTask::jacobian_derivatives(const Model& model, Data& data, const Vector& q) const {
  return frame_derivatives(model, data, q, frame_, pinocchio::LOCAL, 3, 3);
}

bool OrientationTask::value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const {
  return pose_from_matrix(m, false, tolerance, out);
}

void PoseTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                          Matrix& jacobian, bool joints_done) const {
  frame_pass(model, data, q, frame_, pinocchio::LOCAL, joints_done, work.frame_jacobian);
  x = se3_to_pose(data.oMf[frame_]);
  jacobian = work.frame_jacobian;
}

void PoseTask::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                     Eigen::Ref<Vector> error) const {
  error = pose_error(x_d, x);
}

Vector PoseTask::integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const {
  return pose_integrate(x, v);
}

Matrix PoseTask::error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                                const Matrix& jacobian) const {
  return pose_error_jacobian(x_d, x, jacobian);
}

std::vector<Matrix> PoseTask::jacobian_derivatives(const Model& model, Data& data, const Vector& q) const {
  return frame_derivatives(model, data, q, frame_, pinocchio::LOCAL, 0, 6);
}

bool PoseTask::value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const {
  return pose_from_matrix(m, true, tolerance, out);
}

void CenterOfMassTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& /*work*/,
                                  Vector& x, Matrix& jacobian, bool joints_done) const {
  if (joints_done)
    pinocchio::jacobianCenterOfMass(model, data, false);
  else
    pinocchio::jacobianCenterOfMass(model, data, q, false);
  x = data.com[0];
  jacobian = data.Jcom;
}

// ∂J_c/∂θ_k (CenterOfMassTask.jacobian_derivatives): the mass-weighted
// ∂_k(Jv_j − [r_j]×Jω_j) = ∂_k Jv_j − [ω_{j,k} × r_j]×Jω_j − [r_j]×∂_k Jω_j over the bodies j.
std::vector<Matrix> CenterOfMassTask::jacobian_derivatives(const Model& model, Data& data, const Vector& q) const {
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

void RelativeTask::check(const Model& model) const {
  check_frame(model, frame_, "frame");
  check_frame(model, reference_, "reference frame");
}

void RelativeTask::kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                              Matrix& jacobian, bool joints_done) const {
  // M = ᴼM_B⁻¹·ᴼM_A; its LOCAL velocity is V_A − Ad(M⁻¹)·V_B, and d(p_M)/dt = R_M·v_local
  if (!joints_done) pinocchio::computeJointJacobians(model, data, q);
  const pinocchio::SE3& placement = pinocchio::updateFramePlacement(model, data, frame_);
  const pinocchio::SE3& reference = pinocchio::updateFramePlacement(model, data, reference_);
  pinocchio::getFrameJacobian(model, data, frame_, pinocchio::LOCAL, work.frame_jacobian);
  pinocchio::getFrameJacobian(model, data, reference_, pinocchio::LOCAL, work.reference_jacobian);
  const pinocchio::SE3 relative = reference.actInv(placement);
  const Matrix6x local = work.frame_jacobian - relative.inverse().toActionMatrix() * work.reference_jacobian;
  if (pose_) {
    x = se3_to_pose(relative);
    jacobian = local;
  } else {
    x = relative.translation();
    jacobian = relative.rotation() * local.topRows<3>();
  }
}

void RelativeTask::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                         Eigen::Ref<Vector> error) const {
  if (pose_)
    error = pose_error(x_d, x);
  else
    error = x_d - x;
}

Vector RelativeTask::integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const {
  return pose_ ? pose_integrate(x, v) : Vector(x + v);
}

Matrix RelativeTask::error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                                    const Matrix& jacobian) const {
  return pose_ ? pose_error_jacobian(x_d, x, jacobian) : Matrix(-jacobian);
}

// ∂J/∂θ_k (tasks.relative.relative_jacobian_derivatives): with N = M⁻¹ and
// u_k = J_B[:, k] − Ad(M)·J_A[:, k], ∂_k J = ∂_k J_A − Ad(N)·(ad(u_k)·J_B + ∂_k J_B); for the
// position, R_M·([ω_k]×·J[:3] + ∂_k J[:3]) with ω_k = J[3:, k].
std::vector<Matrix> RelativeTask::jacobian_derivatives(const Model& model, Data& data, const Vector& q) const {
  const int nv = model.nv;
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::updateFramePlacements(model, data);
  pinocchio::computeJointKinematicHessians(model, data, q);
  const pinocchio::SE3 relative = data.oMf[reference_].actInv(data.oMf[frame_]);
  Matrix6x jacobian_a = Matrix6x::Zero(6, nv), jacobian_b = Matrix6x::Zero(6, nv);
  pinocchio::getFrameJacobian(model, data, frame_, pinocchio::LOCAL, jacobian_a);
  pinocchio::getFrameJacobian(model, data, reference_, pinocchio::LOCAL, jacobian_b);
  pinocchio::Tensor<double, 3> hessian_a(6, nv, nv), hessian_b(6, nv, nv);
  hessian_a.setZero();
  hessian_b.setZero();
  pinocchio::getFrameKinematicHessian(model, data, frame_, pinocchio::LOCAL, hessian_a);
  pinocchio::getFrameKinematicHessian(model, data, reference_, pinocchio::LOCAL, hessian_b);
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
    if (pose_) {
      out[k] = d_local;
    } else {
      const Eigen::Vector3d omega = local.col(k).tail<3>();
      out[k] = relative.rotation() * (pinocchio::skew(omega) * local.topRows<3>() + d_local.topRows<3>());
    }
  }
  return out;
}

std::shared_ptr<const TaskFunction> external_task_function(std::shared_ptr<ExternalTask> function,
                                                           Eigen::Index values, Eigen::Index size) {
  if (!function || size < 1 || values < 1)
    throw InvalidArgument("an external task needs its function, a value width >= 1 and a dim >= 1");
  if (values != size && !function->own_group())
    throw InvalidArgument("a vector task's value width must equal its dim");
  return std::make_shared<const ExternalTaskFunction>(std::move(function), values, size);
}

Task::Task(std::shared_ptr<const TaskFunction> function_, const std::vector<Eigen::Index>& mask_rows, int nv_,
           const std::string& what)
    : function(std::move(function_)), inner_dim(0), value_size(0), workspace(nv_), nv(nv_) {
  if (!function) throw InvalidArgument("a task needs its kind");
  inner_dim = function->dim();
  value_size = function->value_size();
  for (Eigen::Index row : mask_rows)
    if (row < 0 || row >= inner_dim)
      throw InvalidArgument("mask row " + std::to_string(row) + " is not a row of the " + what);
  rows = mask_rows;
  if (rows.empty())
    for (Eigen::Index i = 0; i < inner_dim; ++i) rows.push_back(i);
}

Task::Task(std::vector<Task> tasks, int nv_)
    : inner_dim(0), value_size(0), workspace(0), members(std::move(tasks)), nv(nv_) {
  if (members.empty()) throw InvalidArgument("a stack needs at least one task");
  for (const Task& member : members) {
    if (member.stack()) throw InvalidArgument("a stack's task cannot be a stack");
    if (member.nv != nv) throw InvalidArgument("a stack's tasks must be built for the same model");
    value_offsets.push_back(value_size);
    row_offsets.push_back(inner_dim);
    value_size += member.value_size;
    inner_dim += member.dim();
    member_x.emplace_back(member.value_size);
    member_jacobian.emplace_back(Matrix::Zero(member.dim(), nv));
  }
  for (Eigen::Index i = 0; i < inner_dim; ++i) rows.push_back(i);
}

void Task::check(const Model& model) const {
  if (model.nv != nv)
    throw InvalidArgument("the task was built for a model with nv = " + std::to_string(nv) + ", not " +
                          std::to_string(model.nv));
  if (function) function->check(model);
  for (const Task& member : members) member.check(model);
}

void Task::kinematics(const Model& model, Data& data, const Vector& q, Vector& x, Matrix& jacobian,
                      bool joints_done) {
  if (stack()) {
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
  Matrix& inner = masked() ? inner_jacobian : jacobian;
  function->kinematics(model, data, q, workspace, x, inner, joints_done);
  if (!masked()) return;
  jacobian.resize(dim(), inner.cols());
  for (Eigen::Index i = 0; i < dim(); ++i) jacobian.row(i) = inner.row(rows[i]);
}

void Task::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) const {
  if (stack()) {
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
    out.resize(inner_dim);
    function->error(x_d, x, out);
    return;
  }
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1> full(inner_dim);
  function->error(x_d, x, full);
  out.resize(dim());
  for (Eigen::Index i = 0; i < dim(); ++i) out[i] = full[rows[i]];
}

Vector Task::error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x) const {
  Vector out;
  error(x_d, x, out);
  return out;
}

bool Task::value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const {
  return !stack() && function->value_from_matrix(m, tolerance, out);
}

bool Task::unit_quaternions(const Eigen::Ref<const Vector>& x, double tolerance) const {
  if (stack()) {
    for (std::size_t i = 0; i < members.size(); ++i)
      if (!members[i].unit_quaternions(x.segment(value_offsets[i], members[i].value_size), tolerance)) return false;
    return true;
  }
  const Eigen::Index at = function->quaternion_at();
  return at < 0 || std::abs(x.segment<4>(at).norm() - 1.0) <= tolerance;
}

Vector Task::integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const {
  if (stack()) {
    Vector out(value_size);
    for (std::size_t i = 0; i < members.size(); ++i)
      out.segment(value_offsets[i], members[i].value_size) =
          members[i].integrate(x.segment(value_offsets[i], members[i].value_size),
                               v.segment(row_offsets[i], members[i].dim()));
    return out;
  }
  Vector full = Vector::Zero(inner_dim);
  for (Eigen::Index i = 0; i < dim(); ++i) full[rows[i]] = v[i];
  return function->integrate(x, full);
}

Matrix Task::error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                            const Matrix& jacobian) const {
  if (stack()) {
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
  if (masked() && !function->linear_error())
    throw InvalidArgument("the error Jacobian of a masked task needs the full inner Jacobian");
  return function->error_jacobian(x_d, x, jacobian);
}

std::vector<Matrix> Task::jacobian_derivatives(const Model& model, Data& data, const Vector& q) const {
  if (stack()) {
    const int nv = model.nv;
    std::vector<Matrix> out(nv, Matrix(dim(), nv));
    for (std::size_t m = 0; m < members.size(); ++m) {
      const std::vector<Matrix> part = members[m].jacobian_derivatives(model, data, q);
      for (int i = 0; i < nv; ++i) out[i].middleRows(row_offsets[m], members[m].dim()) = part[i];
    }
    return out;
  }
  std::vector<Matrix> out = function->jacobian_derivatives(model, data, q);
  if (!masked()) return out;
  for (Matrix& derivative : out) {  // the kept rows
    Matrix kept(dim(), derivative.cols());
    for (Eigen::Index r = 0; r < dim(); ++r) kept.row(r) = derivative.row(rows[r]);
    derivative = kept;
  }
  return out;
}

}  // namespace clik
