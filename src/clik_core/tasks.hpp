// Tasks: x = f(θ) and the task Jacobian J(θ) from one kinematics pass (clik_pin/tasks/).
//
// Conventions as in the Python tasks: position and planar tasks use the LOCAL_WORLD_ALIGNED
// frame Jacobian; orientation and pose use the LOCAL one, errors Log(Rᵀ R_d) / log6(M⁻¹ M_d);
// a pose value is (x, y, z, qx, qy, qz, qw) with qw ≥ 0; a mask keeps rows of e and J. The
// centre of mass is Pinocchio's (world, [m]); a relative task is frame A's placement in frame B,
// M = ᴼM_B⁻¹·ᴼM_A, with the LOCAL Jacobian J_A − Ad(M⁻¹)·J_B of that relative motion. A stack is
// the tasks f = (f₁, …, f_m), J = (J₁; …; J_m) (clik_pin/tasks/stack.py); how its rows are
// weighted and prioritised is the inverse's (inverse.hpp).
//
// Each kind is one class deriving from TaskFunction, declared here (bound as clik_pin._core.PositionTask,
// …, bindings.cpp) and defined in tasks.cpp; Task adds what every kind shares: the mask and the stack.
#pragma once

#include "clik_core/common.hpp"
#include "clik_core/external.hpp"

#include <memory>
#include <string>

namespace clik {

// The workspaces of one kinematics pass, one per Task (a TaskFunction is shared and read-only):
// the frame Jacobian (6, nv) of frame A and a relative task's of frame B, zero outside the
// frames' support columns, which Pinocchio leaves as they are.
struct TaskWorkspace {
  Matrix6x frame_jacobian, reference_jacobian;
  explicit TaskWorkspace(int nv) : frame_jacobian(Matrix6x::Zero(6, nv)), reference_jacobian(Matrix6x::Zero(6, nv)) {}
};

// One kind of task, unmasked (the Python class of the same name in clik_pin.tasks): x = f(θ) of
// value_size() entries, its Jacobian J (dim(), nv) in the task's tangent, e = x_d ⊖ x, x ⊕ v,
// E = ∂e/∂θ and ∂J/∂θ. The defaults are those of a vector task: e = x_d − x (eq. 8),
// x ⊕ v = x + v, E = −J.
class TaskFunction {
 public:
  TaskFunction(Eigen::Index dim, Eigen::Index value_size) : dim_(dim), value_size_(value_size) {}
  virtual ~TaskFunction() = default;

  Eigen::Index dim() const { return dim_; }
  Eigen::Index value_size() const { return value_size_; }
  // The kind's name, that of clik_pin's task class (core_kind); "external" for the user's.
  virtual const char* kind() const = 0;
  // InvalidArgument unless the frames the task reads are frames of `model` (a solver checks once,
  // when it is built, as the bound component methods do at each call).
  virtual void check(const Model& /*model*/) const {}
  // x = f(q), (value_size,), and J(q), (dim, nv), into x and jacobian. `joints_done`: the joint
  // pass at q (computeJointJacobians) is in `data` already (a stack runs it once for all).
  virtual void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work,
                          Vector& x, Matrix& jacobian, bool joints_done) const = 0;
  // e = x_d ⊖ x into `error`, sized (dim,).
  virtual void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                     Eigen::Ref<Vector> error) const {
    error = x_d - x;
  }
  // x ⊕ v, (value_size,); v has shape (dim,).
  virtual Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const { return x + v; }
  // Whether E = −J (a mask keeps rows of E then); otherwise E needs the whole J.
  virtual bool linear_error() const { return true; }
  // E = ∂e/∂θ at fixed x_d, (dim, nv), from J.
  virtual Matrix error_jacobian(const Eigen::Ref<const Vector>& /*x_d*/, const Eigen::Ref<const Vector>& /*x*/,
                                const Matrix& jacobian) const {
    return -jacobian;
  }
  // ∂J/∂θ_i for every tangent direction i: nv matrices of (dim, nv); InvalidArgument if the kind has none.
  virtual std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const;
  // Where the value holds a unit quaternion (qx, qy, qz, qw): its first entry; −1: nowhere
  // (tasks.Task.quaternions_at).
  virtual Eigen::Index quaternion_at() const { return -1; }
  // The stored value of a target given as a matrix (Task::value_from_matrix); false: it takes none.
  virtual bool value_from_matrix(const Eigen::Ref<const Matrix>& /*m*/, double /*tolerance*/, Vector& /*out*/) const {
    return false;
  }

 private:
  Eigen::Index dim_, value_size_;
};

// The built-in kinds, each the C++ class of clik_pin.tasks' Python class of the same name (which
// is its plain reference). Read-only once built: one object may serve many solvers at once.

// A task on one frame (clik_pin.tasks.base.FrameTask).
class OnFrame : public TaskFunction {
 public:
  OnFrame(Eigen::Index dim, Eigen::Index value_size, pinocchio::FrameIndex frame)
      : TaskFunction(dim, value_size), frame_(frame) {}
  pinocchio::FrameIndex frame() const { return frame_; }
  void check(const Model& model) const override;

 protected:
  pinocchio::FrameIndex frame_;
};

// The frame's world position, LOCAL_WORLD_ALIGNED (tasks.position.PositionTask).
class PositionTask final : public OnFrame {
 public:
  explicit PositionTask(pinocchio::FrameIndex frame) : OnFrame(3, 3, frame) {}
  const char* kind() const override { return "position"; }
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const override;
};

// A task on one frame in the world's (x, y) plane (tasks.planar): no Jacobian derivatives.
class OnPlane : public OnFrame {
 public:
  using OnFrame::OnFrame;
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const override;
};

// The frame's (x, y) in the world plane (tasks.planar.PlanarPositionTask).
class PlanarPositionTask final : public OnPlane {
 public:
  explicit PlanarPositionTask(pinocchio::FrameIndex frame) : OnPlane(2, 2, frame) {}
  const char* kind() const override { return "planar-position"; }
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
};

// The frame's (x, y, yaw), yaw wrapped to [−π, π) (tasks.planar.PlanarPoseTask).
class PlanarPoseTask final : public OnPlane {
 public:
  explicit PlanarPoseTask(pinocchio::FrameIndex frame) : OnPlane(3, 3, frame) {}
  const char* kind() const override { return "planar-pose"; }
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
             Eigen::Ref<Vector> error) const override;
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const override;
};

// The frame's orientation as a unit quaternion, LOCAL (tasks.orientation.OrientationTask).
class OrientationTask final : public OnFrame {
 public:
  explicit OrientationTask(pinocchio::FrameIndex frame) : OnFrame(3, 4, frame) {}
  const char* kind() const override { return "orientation"; }
  Eigen::Index quaternion_at() const override { return 0; }
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
             Eigen::Ref<Vector> error) const override;
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const override;
  bool linear_error() const override { return false; }
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) const override;
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const override;
  bool value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const override;
};

// The frame's placement (x, y, z, qx, qy, qz, qw), LOCAL (tasks.pose.PoseTask).
class PoseTask final : public OnFrame {
 public:
  explicit PoseTask(pinocchio::FrameIndex frame) : OnFrame(6, 7, frame) {}
  const char* kind() const override { return "pose"; }
  Eigen::Index quaternion_at() const override { return 3; }
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
             Eigen::Ref<Vector> error) const override;
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const override;
  bool linear_error() const override { return false; }
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) const override;
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const override;
  bool value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const override;
};

// Pinocchio's centre of mass, world, [m] (tasks.com.CenterOfMassTask).
class CenterOfMassTask final : public TaskFunction {
 public:
  CenterOfMassTask() : TaskFunction(3, 3) {}
  const char* kind() const override { return "com"; }
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const override;
};

// Frame A's placement in frame B, M = ᴼM_B⁻¹·ᴼM_A, with the LOCAL Jacobian J_A − Ad(M⁻¹)·J_B of
// that relative motion (tasks.relative): its position or its pose (the two kinds below).
class RelativeTask : public TaskFunction {
 public:
  pinocchio::FrameIndex frame() const { return frame_; }
  pinocchio::FrameIndex reference() const { return reference_; }
  void check(const Model& model) const override;
  void kinematics(const Model& model, Data& data, const Vector& q, TaskWorkspace& work, Vector& x,
                  Matrix& jacobian, bool joints_done) const override;
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
             Eigen::Ref<Vector> error) const override;
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const override;
  bool linear_error() const override { return !pose_; }
  Eigen::Index quaternion_at() const override { return pose_ ? 3 : -1; }
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) const override;
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const override;

 protected:
  RelativeTask(bool pose, pinocchio::FrameIndex frame, pinocchio::FrameIndex reference)
      : TaskFunction(pose ? 6 : 3, pose ? 7 : 3), pose_(pose), frame_(frame), reference_(reference) {}

 private:
  bool pose_;
  pinocchio::FrameIndex frame_, reference_;
};

// Frame A's position in frame B (tasks.relative.RelativePositionTask).
class RelativePositionTask final : public RelativeTask {
 public:
  RelativePositionTask(pinocchio::FrameIndex frame, pinocchio::FrameIndex reference)
      : RelativeTask(false, frame, reference) {}
  const char* kind() const override { return "relative-position"; }
};

// Frame A's pose in frame B (tasks.relative.RelativePoseTask).
class RelativePoseTask final : public RelativeTask {
 public:
  RelativePoseTask(pinocchio::FrameIndex frame, pinocchio::FrameIndex reference) : RelativeTask(true, frame, reference) {}
  const char* kind() const override { return "relative-pose"; }
};

// A task of the user's (external.hpp) as a TaskFunction: values of `values` entries, `size` rows.
std::shared_ptr<const TaskFunction> external_task_function(std::shared_ptr<ExternalTask> function,
                                                           Eigen::Index values, Eigen::Index size);

// A task as the law sees it: one kind, masked to some of its rows, or a stack of such tasks.
struct Task {
  std::shared_ptr<const TaskFunction> function;  // null for a stack
  std::vector<Eigen::Index> rows;  // kept rows of e and J (all by default; MaskedTask otherwise)
  Eigen::Index inner_dim;          // dim of the unmasked task
  Eigen::Index value_size;
  TaskWorkspace workspace;
  Matrix inner_jacobian;  // the unmasked Jacobian of a masked task
  // A stack's tasks, in row order, and where each one's value and rows start in the stack's.
  std::vector<Task> members;
  std::vector<Eigen::Index> value_offsets, row_offsets;
  std::vector<Vector> member_x;  // workspaces of the members' kinematics passes
  std::vector<Matrix> member_jacobian;

  int nv;  // the tangent dimension of the models it runs on (its workspaces' columns)

  // One kind, masked to `mask_rows` (empty: all rows); InvalidArgument names `what` for a row it
  // does not have.
  Task(std::shared_ptr<const TaskFunction> function_, const std::vector<Eigen::Index>& mask_rows, int nv_,
       const std::string& what = "task");

  // A stack of `tasks` (at least one; none of them a stack), unmasked: its value and rows are theirs in turn.
  Task(std::vector<Task> tasks, int nv_);

  // InvalidArgument unless the task runs on `model`: its nv, and the frames of each kind in it.
  void check(const Model& model) const;

  bool stack() const { return function == nullptr; }
  Eigen::Index dim() const { return static_cast<Eigen::Index>(rows.size()); }
  bool masked() const { return dim() != inner_dim; }

  // One kinematics pass at q: x = f(q), shape (value_size,), and J(q), shape (dim, nv).
  // Writes into x and jacobian (no allocation once they have their sizes). `joints_done`: the
  // joint pass at q (computeJointJacobians) is in `data` already (a stack runs it once for all).
  void kinematics(const Model& model, Data& data, const Vector& q, Vector& x, Matrix& jacobian,
                  bool joints_done = false);

  // e = x_d ⊖ x, shape (dim,), into `out` (no allocation once it has its size).
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) const;

  Vector error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x) const;

  // The stored value of a target given as a matrix (clik_pin.poses.task_value): a 4×4 homogeneous
  // pose for a pose task, a 3×3 rotation for an orientation task, into `out` (value_size,). False
  // when the task takes no matrix or this one is not a pose or rotation (RᵀR = I within
  // `tolerance` in the Frobenius norm, det R > 0, last row 0 0 0 1 as numpy.allclose has it).
  bool value_from_matrix(const Eigen::Ref<const Matrix>& m, double tolerance, Vector& out) const;

  // Whether every quaternion in the value x (value_size,) has |‖q‖ − 1| ≤ tolerance (false for NaN).
  bool unit_quaternions(const Eigen::Ref<const Vector>& x, double tolerance) const;

  // x ⊕ v (the inverse of error), shape (value_size,); v has shape (dim,).
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) const;

  // ∂e/∂θ of e(θ) = x_d ⊖ f(θ) at fixed x_d, (dim, nv) (Task.error_jacobian): −J for vector
  // tasks, −Jlog3(E)·Eᵀ·J with E = RᵀR_d (orientation), −Jlog6(E)·Ad(E⁻¹)·J with E = M⁻¹M_d (pose).
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) const;

  // ∂J/∂θ_i for every tangent direction i: out[i] has shape (dim, nv) (clik_pin.reference.hessian).
  std::vector<Matrix> jacobian_derivatives(const Model& model, Data& data, const Vector& q) const;
};

}  // namespace clik
