// Solver (solver.hpp): a SolverConfig checked and turned into the core's task, inverse, law,
// integrator and limits; whole runs and single control cycles.
#include "clik_core/solver_state.hpp"

#include <pinocchio/algorithm/frames.hpp>

#include <cstring>

namespace clik {

namespace {

// The configuration's inverse, checked against the task's rows and the model once.
Inverse checked_inverse(const SolverConfig& config, const Model& model, Eigen::Index task_dim) {
  if (!config.inverse) throw InvalidArgument("core configuration lacks its inverse");
  const Inverse& inverse = *config.inverse;
  if (!inverse.covers_rows(task_dim))
    throw InvalidArgument("a stack's row weights and levels must cover its " + std::to_string(task_dim) + " rows");
  if (inverse.objective) inverse.objective->check(model);
  return inverse;
}

// The configuration's task, checked against the model once (its nv and every kind's frames).
const Task& checked_task(const SolverConfig& config, const Model& model) {
  if (!config.task) throw InvalidArgument("core configuration lacks its task");
  config.task->check(model);
  return *config.task;
}

// The saturation's limits (backend.core_config, from saturation.VelocityBounds).
VelocityBounds make_bounds(const SaturationLimits& config, const Model& model) {
  VelocityBounds bounds;
  for (long i : config.q_index) bounds.q_index.push_back(i);
  for (long i : config.v_index) bounds.v_index.push_back(i);
  bounds.lower = config.lower;
  bounds.upper = config.upper;
  bounds.max_speed = config.max_speed;
  const std::size_t count = bounds.q_index.size();
  bool valid = bounds.v_index.size() == count && static_cast<std::size_t>(bounds.lower.size()) == count &&
               static_cast<std::size_t>(bounds.upper.size()) == count && bounds.max_speed.size() == model.nv;
  for (std::size_t b = 0; valid && b < count; ++b)
    valid = bounds.q_index[b] >= 0 && bounds.q_index[b] < model.nq && bounds.v_index[b] >= 0 &&
            bounds.v_index[b] < model.nv;
  if (!valid) throw InvalidArgument("the saturation's limits must index (nq,) and (nv,) coordinates");
  return bounds;
}

void check_vector(const VectorRef& v, Eigen::Index size) {
  if (v.size() != size || !all_finite(v)) throw BadInput("bad input");
}

}  // namespace

// The implicit solvers (implicit_solvers.hpp) on the two laws a step solves.
StepRecord FixedPoint::solve(ImplicitProblem<ClikLaw>& problem) const { return fixed_point(problem, rule); }
StepRecord FixedPoint::solve(ImplicitProblem<SaturatedLaw>& problem) const { return fixed_point(problem, rule); }
StepRecord Newton::solve(ImplicitProblem<ClikLaw>& problem) const { return NewtonIteration{*this}.solve(problem); }
StepRecord Newton::solve(ImplicitProblem<SaturatedLaw>& problem) const {
  return NewtonIteration{*this}.solve(problem);
}

Solver::State::State(std::shared_ptr<const Model> model_, const SolverConfig& config)
    : model(std::move(model_)),
      law(*model, checked_task(config, *model), Inverse(), config.alpha),
      space(*model),
      integrator{config.method, law, space, config.dt,
                 config.solver ? config.solver : std::make_shared<const FixedPoint>()},
      nq(model->nq),
      nv(model->nv),
      njoints(model->njoints),
      nframes(model->nframes),
      lower(model->lowerPositionLimit),
      upper(model->upperPositionLimit),
      lower_velocity(model->lowerVelocityLimit),
      upper_velocity(model->upperVelocityLimit),
      rotation_tolerance(config.rotation_tolerance) {
  law.inverse = checked_inverse(config, *model, law.task.dim());  // a stack's weights and levels cover its rows
  if (config.clamp && config.saturation)
    throw InvalidArgument("the joint limits are either clamped or saturated, not both");
  if (config.clamp) {
    const ClampLimits& clamp = *config.clamp;
    if (clamp.lower.size() != model->nq || clamp.upper.size() != model->nq ||
        (clamp.max_step.size() != 0 && clamp.max_step.size() != model->nv))
      throw InvalidArgument("joint limits must have shape (nq,) and velocity limits (nv,)");
    space.limited = true;
    space.lower = clamp.lower;
    space.upper = clamp.upper;
    space.max_step = clamp.max_step;
  }
  if (config.saturation) {
    saturated_law = std::make_unique<SaturatedLaw>(law, make_bounds(*config.saturation, *model), integrator.dt);
    saturating = std::make_unique<SaturatingIntegrator>(
        Integrator<SaturatedLaw>{integrator.method, *saturated_law, space, integrator.dt, integrator.solver},
        *saturated_law);
  }
}

void Solver::State::set_path(const RowMatrix& x_d, const RowMatrix& dx_d) {
  if (x_d.cols() != law.task.value_size || dx_d.cols() != law.task.dim() || x_d.rows() != dx_d.rows() ||
      x_d.rows() < 1)
    throw BadInput("bad path");
  law.x_d = x_d;
  law.dx_d = dx_d;
}

namespace {
// Bit for bit (NaN equals NaN), so that an unchanged limit never reads as changed.
bool same_bits(const Vector& a, const Vector& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}
}  // namespace

void Solver::State::check_model() const {
  const Model& m = *model;
  if (m.nq != nq || m.nv != nv || m.njoints != njoints || m.nframes != nframes) throw ModelChanged("structure");
  if (!same_bits(m.lowerPositionLimit, lower) || !same_bits(m.upperPositionLimit, upper) ||
      !same_bits(m.lowerVelocityLimit, lower_velocity) || !same_bits(m.upperVelocityLimit, upper_velocity))
    throw ModelChanged("limits");
}

ClikLaw& Solver::law_on_path(const RowMatrix& x_d, const RowMatrix& dx_d) {
  state_->set_path(x_d, dx_d);
  return state_->law;
}

Solver::Solver(const CoreModel& model, const SolverConfig& config)
    : state_(std::make_unique<State>(model.model, config)) {}

Solver::~Solver() = default;

int Solver::nq() const { return state_->model->nq; }
int Solver::value_size() const { return static_cast<int>(state_->law.task.value_size); }
int Solver::dim() const { return static_cast<int>(state_->law.task.dim()); }
long Solver::evaluations() const { return state_->law.evaluations; }

RunRecords Solver::run(const Vector& q0, const RowMatrix& x_d, const RowMatrix& dx_d, double max_error,
                       double max_configuration, StepObserver* observer) {
  State& s = *state_;
  check_vector(q0, s.model->nq);
  s.set_path(x_d, dx_d);
  const StopRule rule{max_error, max_configuration};
  return s.saturating ? simulate(*s.saturating, s.law, q0, rule, observer)
                      : simulate(s.integrator, s.law, q0, rule, observer);
}

void Solver::step(const VectorRef& q, const VectorRef& x_d, const VectorRef& dx_d, const VectorRef* x_d_next,
                  const VectorRef* dx_d_next, Eigen::Ref<Vector> out, CycleData& cycle) {
  State& s = *state_;
  s.check_model();
  ClikLaw& law = s.law;
  const Eigen::Index value_size = law.task.value_size, dim = law.task.dim();
  check_vector(q, s.model->nq);
  check_vector(x_d, value_size);
  check_vector(dx_d, dim);
  if (x_d_next) check_vector(*x_d_next, value_size);
  if (dx_d_next) check_vector(*dx_d_next, dim);
  // a pose's or orientation's quaternion must be a rotation's (ClikController._checked names the problem)
  if (!law.task.unit_quaternions(x_d, s.rotation_tolerance) ||
      (x_d_next && !law.task.unit_quaternions(*x_d_next, s.rotation_tolerance)))
    throw BadInput("not a unit quaternion");
  if (out.size() != s.model->nq) throw BadInput("bad output");
  if (law.x_d.rows() != 2 || law.x_d.cols() != value_size || law.dx_d.cols() != dim) {
    law.x_d.resize(2, value_size);
    law.dx_d.resize(2, dim);
  }
  law.x_d.row(0) = x_d.transpose();
  law.dx_d.row(0) = dx_d.transpose();
  law.dx_d.row(1) = dx_d_next ? dx_d_next->transpose() : dx_d.transpose();
  if (x_d_next) {
    law.x_d.row(1) = x_d_next->transpose();
  } else if (s.integrator.method.weight > 0.0 || s.integrator.method.implicit) {  // EE never reads step k+1
    law.x_d.row(1) = law.task.integrate(x_d, s.integrator.dt * dx_d).transpose();
  }
  s.q_buffer = q;
  cycle.record = s.saturating ? s.saturating->step(s.q_buffer, 0) : s.integrator.step(s.q_buffer, 0);
  out = cycle.record.q;
  held_limits(cycle);
}

bool Solver::value_from_matrix(const Eigen::Ref<const Matrix>& m, Vector& out) const {
  return state_->law.task.value_from_matrix(m, state_->rotation_tolerance, out);
}

// The joints the step just taken held at a limit and its scale, into `cycle` (Solver::step).
void Solver::held_limits(CycleData& cycle) const {
  const State& s = *state_;
  cycle.held.setZero(s.model->nv);
  if (s.saturating) {
    for (Eigen::Index i = 0; i < cycle.held.size(); ++i) cycle.held[i] = s.saturating->last_saturated[i];
    cycle.scale = s.saturating->last_scale;
    return;
  }
  cycle.scale = s.space.limited ? s.space.last_scale : 1.0;
  if (!s.space.limited) return;
  for (Eigen::Index i : s.space.last_clamped)
    for (pinocchio::JointIndex j = 1; j < s.model->joints.size(); ++j) {
      const auto& joint = s.model->joints[j];
      if (joint.nq() == 1 && joint.nv() == 1 && joint.idx_q() == i) cycle.held[joint.idx_v()] = 1;
    }
}

namespace {

// The bound's relative round-off allowance: it stands for the value only this far above the cutoff.
constexpr double BOUND_ROUND_OFF = 1e-9;
// Above this σ_min/σ_max the Gram matrix J·Jᵀ gives it to ~ε/(2·ratio) ≤ 5e-14; below, the SVD.
constexpr double GRAM_MEASURE_FLOOR = 1e-3;

// tr(G⁻¹) = Σ 1/λ_i of a positive definite G (m×m), from G = L·D·Lᵀ (L unit lower triangular,
// no pivoting): tr(G⁻¹) = Σ_i ‖row i of L⁻¹‖²/d_i; 0 where a pivot d_i is not > 0. The factorization
// is backward stable, so a numerically singular G shows as a pivot at round-off level (a huge
// trace, a tiny bound), where ratios of its minors to its determinant, both round-off, would not.
template <typename Gram>
double inverse_trace(const Gram& g) {
  const Eigen::Index m = g.rows();
  Gram lower = Gram::Identity(m, m);
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, Gram::MaxRowsAtCompileTime, 1> pivots(m);
  for (Eigen::Index j = 0; j < m; ++j) {
    double pivot = g(j, j);
    for (Eigen::Index k = 0; k < j; ++k) pivot -= lower(j, k) * lower(j, k) * pivots[k];
    if (!(pivot > 0.0)) return 0.0;
    pivots[j] = pivot;
    for (Eigen::Index i = j + 1; i < m; ++i) {
      double entry = g(i, j);
      for (Eigen::Index k = 0; k < j; ++k) entry -= lower(i, k) * lower(j, k) * pivots[k];
      lower(i, j) = entry / pivot;
    }
  }
  double trace = 0.0;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, Gram::MaxRowsAtCompileTime, 1> row(m);  // row i of L⁻¹
  for (Eigen::Index i = 0; i < m; ++i) {  // r·L = e_iᵀ by back substitution, r_k = 0 for k > i
    row[i] = 1.0;
    for (Eigen::Index j = i - 1; j >= 0; --j) {
      double entry = 0.0;
      for (Eigen::Index k = j + 1; k <= i; ++k) entry -= row[k] * lower(k, j);
      row[j] = entry;
    }
    double squares = 0.0;  // ‖row‖², summed in a loop (Eigen's packets read past a 3-row bound, says GCC)
    for (Eigen::Index k = 0; k <= i; ++k) squares += row[k] * row[k];
    trace += squares / pivots[i];
  }
  return trace;
}

// A lower bound of σ_min/σ_max from the Gram matrix G = J·Jᵀ (m×m), or 0 where G is not
// numerically positive definite: σ²_min = λ_min(G) ≥ 1/tr(G⁻¹) and σ²_max = λ_max(G) ≤
// min(tr G, ‖G‖∞); within a factor m of the value.
template <typename Gram>
double singular_measure_floor(const Gram& gram) {
  const double inverse_sum = inverse_trace(gram);
  const double largest = std::min(gram.trace(), gram.cwiseAbs().rowwise().sum().maxCoeff());
  if (!(inverse_sum > 0.0 && largest > 0.0)) return 0.0;
  return std::sqrt(1.0 / (inverse_sum * largest));
}

// σ_min/σ_max itself (status.relative_singular_measures): σ² are the eigenvalues of G = J·Jᵀ
// (m×m, a fraction of an SVD of J), except near singular, where squaring κ(J) would cost digits
// and the SVD of J itself is used, as numpy's.
template <typename Gram>
double exact_singular_measure(const Matrix& jacobian, const Gram& gram) {
  if (jacobian.rows() <= jacobian.cols()) {
    const Eigen::SelfAdjointEigenSolver<Matrix> eigen(gram, Eigen::EigenvaluesOnly);
    const Vector& squares = eigen.eigenvalues();  // ascending
    const double largest = squares[squares.size() - 1];
    if (eigen.info() == Eigen::Success && largest > 0.0 && squares[0] > 0.0) {
      const double measure = std::sqrt(squares[0] / largest);
      if (measure >= GRAM_MEASURE_FLOOR) return measure;
    }
  }
  const Vector values = Eigen::JacobiSVD<Matrix>(jacobian).singularValues();
  const double largest = values[0];
  return largest > 0.0 ? values[values.size() - 1] / largest : 0.0;
}

template <typename Gram>
double recorded_measure(const Matrix& jacobian) {
  const Gram gram = gram_matrix<Gram>(jacobian);
  if (jacobian.rows() <= jacobian.cols()) {
    const double floor = singular_measure_floor(gram);
    if (floor >= EXACT_MEASURE_BELOW * (1.0 + BOUND_ROUND_OFF)) return floor;  // the verdict reads no more of it
  }
  return exact_singular_measure(jacobian, gram);
}

}  // namespace

double recorded_singular_measure(const Matrix& jacobian) {
  if (jacobian.size() == 0 || !jacobian.allFinite()) return NaN;
  // no allocation per step; a task of 3 rows (a position, an orientation) in a fixed size, whose
  // loops the compiler unrolls (70 against 86 ns), up to 3 rows in the smaller type
  if (jacobian.rows() == 3) return recorded_measure<Eigen::Matrix3d>(jacobian);
  if (jacobian.rows() < 3) return recorded_measure<SmallMatrix>(jacobian);
  if (jacobian.rows() <= MAX_TASK_ROWS) return recorded_measure<TaskGram>(jacobian);
  return recorded_measure<Matrix>(jacobian);
}

// The bench's floor (solver.hpp): the bare Pinocchio calls of an explicit Euler CLIK step on a
// position task, eqs. (5) and (7), and nothing else. Here, beside the solver, because it
// instantiates nothing the solver does not already (a unit of its own cost 45 s of compiling).
Vector bare_position_loop(const CoreModel& core_model, long frame_id, const Vector& q0, const RowMatrix& x_d,
                          const RowMatrix& dx_d, double alpha, double dt) {
  const Model& model = *core_model.model;
  if (frame_id < 0 || frame_id >= static_cast<long>(model.nframes) || q0.size() != model.nq || x_d.cols() != 3 ||
      dx_d.cols() != 3 || dx_d.rows() != x_d.rows())
    throw InvalidArgument("bare_position_loop needs a frame of the model, q0 (nq,) and a 3-D path");
  pinocchio::Data data(model);
  Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, model.nv);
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

// ---------------------------------------------------------------- the components one at a time

namespace {
// A velocity box [lower, upper] around zero of a model's nv coordinates, or BadInput.
void check_box(const Vector& lower, const Vector& upper, Eigen::Index nv) {
  if (lower.size() != nv || upper.size() != nv || !(lower.array() <= 0.0).all() || !(upper.array() >= 0.0).all())
    throw BadInput("a velocity box needs lower <= 0 <= upper, (" + std::to_string(nv) + ",) each");
}
}  // namespace

std::tuple<Vector, ByteVector, double, int> sns_saturation(const Matrix& jacobian, const Vector& task_vector,
                                                           const Vector& lower, const Vector& upper,
                                                           const Inverse& inverse) {
  if (task_vector.size() != jacobian.rows() || !inverse.covers_rows(jacobian.rows()))
    throw BadInput("J (m, nv) and t (m,) must match each other and the inverse's rows");
  check_box(lower, upper, jacobian.cols());
  const Saturation result = saturate(jacobian, task_vector, lower, upper, inverse, inverse.apply(jacobian, task_vector));
  return {result.velocity, result.saturated.cast<std::uint8_t>().matrix(), result.scale, result.critical};
}

struct LawAtSample::State {
  std::shared_ptr<const Model> model;
  ClikLaw law;

  State(std::shared_ptr<const Model> model_, const SolverConfig& config)
      : model(std::move(model_)), law(*model, checked_task(config, *model), Inverse(), config.alpha) {
    law.inverse = checked_inverse(config, *model, law.task.dim());
  }

  // The law's path set to the one sample x_d, Δx_d, and its kinematics at q.
  Kinematics at_sample(const Vector& q, const Vector& x_d, const Vector& dx_d) {
    check_vector(q, model->nq);
    if (x_d.size() != law.task.value_size || dx_d.size() != law.task.dim())
      throw BadInput("x_d must have shape (" + std::to_string(law.task.value_size) + ",) and dx_d (" +
                     std::to_string(law.task.dim()) + ",)");
    law.x_d = x_d.transpose();
    law.dx_d = dx_d.transpose();
    return law.evaluate(q);
  }

  // The law inside the velocity box [lower, upper] (SNS), at step 0 of the one-sample path.
  SaturatedLaw saturated(const Vector& lower, const Vector& upper) {
    check_box(lower, upper, model->nv);
    SaturatedLaw out(law, VelocityBounds{}, 1.0);
    out.lower = lower;
    out.upper = upper;
    out.set_box(0);
    return out;
  }
};

LawAtSample::LawAtSample(const CoreModel& model, std::shared_ptr<const Task> task,
                         std::shared_ptr<const Inverse> inverse, double alpha) {
  SolverConfig config;
  config.task = std::move(task);
  config.inverse = std::move(inverse);
  config.alpha = alpha;
  state_ = std::make_unique<State>(model.model, config);
}

LawAtSample::~LawAtSample() = default;
LawAtSample::LawAtSample(LawAtSample&&) noexcept = default;

long LawAtSample::evaluations() const { return state_->law.evaluations; }

Vector LawAtSample::velocity(const Vector& q, const Vector& x_d, const Vector& dx_d, const Vector& lower,
                             const Vector& upper) {
  State& s = *state_;
  const Kinematics kinematics = s.at_sample(q, x_d, dx_d);
  if (lower.size() == 0 && upper.size() == 0) return s.law.velocity(kinematics, 0);
  return s.saturated(lower, upper).velocity(kinematics, 0);
}

Matrix LawAtSample::velocity_jacobian(const Vector& q, const Vector& x_d, const Vector& dx_d, bool exact,
                                      const Vector& lower, const Vector& upper) {
  State& s = *state_;
  const Kinematics kinematics = s.at_sample(q, x_d, dx_d);
  if (lower.size() == 0 && upper.size() == 0)
    return s.law.velocity_jacobian(kinematics, s.law.velocity(kinematics, 0), 0, exact);
  SaturatedLaw saturated = s.saturated(lower, upper);
  return saturated.velocity_jacobian(kinematics, saturated.velocity(kinematics, 0), 0, exact);
}

}  // namespace clik
