// Tasks: x = f(θ) and the task Jacobian J(θ) from one kinematics pass (clik_pin/tasks/).
//
// Conventions as in the Python tasks: position and planar tasks use the LOCAL_WORLD_ALIGNED
// frame Jacobian; orientation and pose use the LOCAL one, errors Log(Rᵀ R_d) / log6(M⁻¹ M_d);
// a pose value is (x, y, z, qx, qy, qz, qw) with qw ≥ 0; a mask keeps rows of e and J. The
// centre of mass is Pinocchio's (world, [m]); a relative task is frame A's placement in frame B,
// M = ᴼM_B⁻¹·ᴼM_A, with the LOCAL Jacobian J_A − Ad(M⁻¹)·J_B of that relative motion. A stack is
// the tasks f = (f₁, …, f_m), J = (J₁; …; J_m) (clik_pin/tasks/stack.py); how its rows are
// weighted and prioritised is the inverse's (inverse.hpp).
#pragma once

#include "clik_core/common.hpp"
#include "clik_core/external.hpp"

#include <memory>

namespace clik {

enum class TaskKind {
  position, orientation, pose, planar_position, planar_pose, center_of_mass, relative_position, relative_pose, stack,
  external
};

inline TaskKind task_kind(const std::string& name) {
  if (name == "position") return TaskKind::position;
  if (name == "orientation") return TaskKind::orientation;
  if (name == "pose") return TaskKind::pose;
  if (name == "planar-position") return TaskKind::planar_position;
  if (name == "planar-pose") return TaskKind::planar_pose;
  if (name == "com") return TaskKind::center_of_mass;
  if (name == "relative-position") return TaskKind::relative_position;
  if (name == "relative-pose") return TaskKind::relative_pose;
  throw InvalidArgument("the compiled core has no task " + name);
}

// Python's a % b for floats (sign of b), used by wrap_angle.
inline double python_mod(double a, double b) {
  double mod = std::fmod(a, b);
  if (mod != 0.0 && ((b < 0) != (mod < 0))) mod += b;
  return mod;
}

// Angle wrapped to [−π, π) (clik_pin.tasks.planar.wrap_angle).
inline double wrap_angle(double angle) { return python_mod(angle + M_PI, 2.0 * M_PI) - M_PI; }

// Unit quaternion (qx, qy, qz, qw) of a rotation, qw ≥ 0 (tasks.orientation.rotation_to_quaternion).
inline Eigen::Vector4d rotation_to_quaternion(const Eigen::Matrix3d& rotation) {
  Eigen::Vector4d coeffs = Eigen::Quaterniond(rotation).coeffs();
  return coeffs[3] < 0 ? Eigen::Vector4d(-coeffs) : coeffs;
}

// Rotation of a stored quaternion (x, y, z, w), normalised first (tasks.orientation.quaternion_to_rotation).
inline Eigen::Matrix3d quaternion_to_rotation(const Eigen::Ref<const Vector>& x) {
  Eigen::Quaterniond quaternion(x[3], x[0], x[1], x[2]);
  quaternion.normalize();
  return quaternion.toRotationMatrix();
}

// SE3 of a stored pose (x, y, z, qx, qy, qz, qw), quaternion normalised (tasks.pose.pose_to_se3).
inline pinocchio::SE3 pose_to_se3(const Eigen::Ref<const Vector>& x) {
  Eigen::Vector4d coeffs = x.segment<4>(3);
  coeffs /= coeffs.norm();
  Eigen::Quaterniond quaternion(coeffs[3], coeffs[0], coeffs[1], coeffs[2]);
  return pinocchio::SE3(quaternion.matrix(), x.head<3>());
}

// (x, y, z, qx, qy, qz, qw) of a placement, qw ≥ 0 (tasks.pose.se3_to_pose).
inline Vector se3_to_pose(const pinocchio::SE3& placement) {
  Vector x(7);
  x.head<3>() = placement.translation();
  x.tail<4>() = Eigen::Quaterniond(placement.rotation()).coeffs();
  if (x[6] < 0) x.tail<4>() = -x.tail<4>();
  return x;
}

struct Task {
  TaskKind kind;
  pinocchio::FrameIndex frame_id;
  pinocchio::FrameIndex reference_id = 0;  // frame B of a relative task
  std::vector<Eigen::Index> rows;  // kept rows of e and J (all by default; MaskedTask otherwise)
  Eigen::Index inner_dim;          // dim of the unmasked task
  Eigen::Index value_size;
  Matrix6x frame_jacobian;         // workspaces: the frame Jacobian, the unmasked task Jacobian
  Matrix inner_jacobian;
  Matrix6x reference_jacobian;             // a relative task's frame Jacobian of B
  std::shared_ptr<ExternalTask> external;  // f and J of an external task (TaskKind::external)
  // A stack's tasks, in row order, and where each one's value and rows start in the stack's.
  std::vector<Task> members;
  std::vector<Eigen::Index> value_offsets, row_offsets;
  std::vector<Vector> member_x;  // workspaces of the members' kinematics passes
  std::vector<Matrix> member_jacobian;

  Task(TaskKind kind_, pinocchio::FrameIndex frame_id_, const std::vector<Eigen::Index>& mask_rows, int nv,
       pinocchio::FrameIndex reference_id_ = 0);

  // An external task (external.hpp) with values of `values` entries and `size` error rows, unmasked.
  Task(std::shared_ptr<ExternalTask> function, Eigen::Index values, Eigen::Index size, int nv);

  // A stack of `tasks` (at least one; none of them a stack), unmasked: its value and rows are theirs in turn.
  Task(std::vector<Task> tasks, int nv);

  Eigen::Index dim() const { return static_cast<Eigen::Index>(rows.size()); }
  bool masked() const { return dim() != inner_dim; }

  // One kinematics pass at q: x = f(q), shape (value_size,), and J(q), shape (dim, nv).
  // Writes into x and jacobian (no allocation once they have their sizes). `joints_done`: the
  // joint pass at q (computeJointJacobians) is in `data` already (a stack runs it once for all).
  void kinematics(const Model& model, Data& data, const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian,
                  bool joints_done = false);

  // e = x_d ⊖ x, shape (dim,), into `out` (no allocation once it has its size).
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) const;

  Vector error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x) const;

  // The stored value of a target given as a matrix (clik_pin.poses.task_value): a 4×4 homogeneous
  // pose for a pose task, a 3×3 rotation for an orientation task, into `out` (value_size,). False
  // when the task takes no matrix or this one is not a pose or rotation (RᵀR = I within
  // `tolerance` in the Frobenius norm, det R > 0, last row 0 0 0 1 as numpy.allclose has it).
  bool value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const;

  // x ⊕ v (the inverse of error), shape (value_size,); v has shape (dim,).
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const;

  // ∂e/∂θ of e(θ) = x_d ⊖ f(θ) at fixed x_d, (dim, nv) (Task.error_jacobian): −J for vector
  // tasks, −Jlog3(E)·Eᵀ·J with E = RᵀR_d (orientation), −Jlog6(E)·Ad(E⁻¹)·J with E = M⁻¹M_d (pose).
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) const;

  // ∂J/∂θ_i for every tangent direction i: out[i] has shape (dim, nv) (clik_pin.hessian).
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Eigen::Ref<const Vector>& q) const;

 private:
  // The kept rows of unmasked derivatives out[k], (inner_dim, nv) each.
  std::vector<Matrix> select_rows(std::vector<Matrix> out) const;

  // ∂J_c/∂θ_k of the centre of mass (tasks.com.CenterOfMassTask.jacobian_derivatives): the mass-weighted
  // ∂_k(Jv_j − [r_j]×Jω_j) = ∂_k Jv_j − [ω_{j,k} × r_j]×Jω_j − [r_j]×∂_k Jω_j over the bodies j.
  static std::vector<Matrix> center_of_mass_derivatives(const Model& model, Data& data, const Eigen::Ref<const Vector>& q);

  // ∂J/∂θ_k of a relative task (tasks.relative.relative_jacobian_derivatives): with N = M⁻¹ and
  // u_k = J_B[:, k] − Ad(M)·J_A[:, k], ∂_k J = ∂_k J_A − Ad(N)·(ad(u_k)·J_B + ∂_k J_B); for the
  // position, R_M·([ω_k]×·J[:3] + ∂_k J[:3]) with ω_k = J[3:, k].
  std::vector<Matrix> relative_derivatives(const Model& model, Data& data, const Eigen::Ref<const Vector>& q) const;

  // The unmasked error, (inner_dim,).
  template <typename Out>
  void full_error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Out& full) const;
};

}  // namespace clik
