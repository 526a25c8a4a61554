// clik_pin._core: the compiled CLIK core (docs/core.md). The one translation unit: the headers
// mirror the Python modules (tasks, inverse, law, integrator, solvers, simulate); this file only
// converts between Python and C++. clik_pin/backend.py is its only caller.
#include "clik_core/simulate.hpp"
#include "clik_core/theorem1.hpp"

#include <pinocchio/serialization.hpp>

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/shared_ptr.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <memory>

namespace nb = nanobind;
using namespace nb::literals;

namespace clik {

// A pinocchio::Model rebuilt from pin.Model.saveToString(): no cross-binding cast.
struct CoreModel {
  std::shared_ptr<const Model> model;

  explicit CoreModel(const std::string& serialized) {
    auto loaded = std::make_shared<Model>();
    try {
      loaded->loadFromString(serialized);
    } catch (const std::exception& error) {
      throw InvalidArgument(std::string("the compiled core cannot read this model (pin.Model.saveToString): ") +
                            error.what());
    }
    model = loaded;
  }
  int nq() const { return model->nq; }
  int nv() const { return model->nv; }
  int nframes() const { return static_cast<int>(model->nframes); }
};

// Inputs the core rejects; backend.py reruns the Python checks to raise their exact message.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A 1-D float64 array of a given length and finite entries, read in place through the buffer
// protocol; anything else is BadInput (the Python checks then say what is wrong).
struct FloatBuffer {
  Py_buffer view{};

  FloatBuffer(nb::handle object, Eigen::Index size, bool writable = false) {
    const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(object.ptr(), &view, flags) != 0) {
      PyErr_Clear();
      throw BadInput("not a float64 buffer");
    }
    const std::string format = view.format ? view.format : "";
    const bool is_double = view.itemsize == 8 && (format == "d" || format == "<d" || format == "=d");
    if (view.ndim != 1 || !is_double || view.shape[0] != size || (!writable && !all_finite(map()))) {
      PyBuffer_Release(&view);
      throw BadInput("bad vector");
    }
  }
  ~FloatBuffer() { PyBuffer_Release(&view); }
  FloatBuffer(const FloatBuffer&) = delete;
  FloatBuffer& operator=(const FloatBuffer&) = delete;

  Eigen::Map<const Vector> map() const { return {static_cast<const double*>(view.buf), view.shape[0]}; }
  Eigen::Map<Vector> map_mutable() { return {static_cast<double*>(view.buf), view.shape[0]}; }
};

template <typename T>
T item(const nb::dict& config, const char* key) {
  if (!config.contains(key)) throw InvalidArgument(std::string("core configuration lacks '") + key + "'");
  return nb::cast<T>(config[key]);
}

inline Inverse make_inverse(const nb::dict& config, const Model& model) {
  Inverse inverse;
  const std::string kind = item<std::string>(config, "inverse");
  if (kind == "minimum-norm") {
    inverse.kind = InverseKind::minimum_norm;
    inverse.threshold = item<double>(config, "threshold");
  } else if (kind == "damped") {
    inverse.kind = InverseKind::damped;
    inverse.damping = item<double>(config, "damping");
  } else if (kind == "singularity-robust") {
    inverse.kind = InverseKind::singularity_robust;
    inverse.threshold = item<double>(config, "threshold");
    inverse.damping = item<double>(config, "max_damping");
  } else {
    throw InvalidArgument("the compiled core has no inverse " + kind);
  }
  const std::string objective = item<std::string>(config, "objective");
  if (objective == "none") return inverse;
  inverse.objective = objective == "posture" ? ObjectiveKind::posture : ObjectiveKind::joint_centering;
  inverse.gain = item<double>(config, "gain");
  inverse.q_ref = item<Vector>(config, "q_ref");
  inverse.bounded = item<std::vector<bool>>(config, "bounded");
  if (inverse.q_ref.size() != model.nq || static_cast<int>(inverse.bounded.size()) != model.nq)
    throw InvalidArgument("the null-space objective's q_ref must have shape (" + std::to_string(model.nq) + ",)");
  return inverse;
}

inline Task make_task(const nb::dict& config, const Model& model) {
  const long frame_id = item<long>(config, "frame_id");
  if (frame_id < 0 || frame_id >= static_cast<long>(model.nframes))
    throw InvalidArgument("frame id " + std::to_string(frame_id) + " is not in the model (it has " +
                          std::to_string(model.nframes) + " frames)");
  std::vector<Eigen::Index> rows;
  for (long row : item<std::vector<long>>(config, "rows")) rows.push_back(row);
  return Task(task_kind(item<std::string>(config, "task")), static_cast<pinocchio::FrameIndex>(frame_id), rows,
              model.nv);
}

// The saturation's limits from the config (backend.core_config, from saturation.VelocityBounds).
inline VelocityBounds make_bounds(const nb::dict& config, const Model& model) {
  VelocityBounds bounds;
  for (long i : item<std::vector<long>>(config, "q_index")) bounds.q_index.push_back(i);
  for (long i : item<std::vector<long>>(config, "v_index")) bounds.v_index.push_back(i);
  bounds.lower = item<Vector>(config, "lower");
  bounds.upper = item<Vector>(config, "upper");
  bounds.max_speed = item<Vector>(config, "max_speed");
  const std::size_t count = bounds.q_index.size();
  bool valid = bounds.v_index.size() == count && static_cast<std::size_t>(bounds.lower.size()) == count &&
               static_cast<std::size_t>(bounds.upper.size()) == count && bounds.max_speed.size() == model.nv;
  for (std::size_t b = 0; valid && b < count; ++b)
    valid = bounds.q_index[b] >= 0 && bounds.q_index[b] < model.nq && bounds.v_index[b] >= 0 &&
            bounds.v_index[b] < model.nv;
  if (!valid) throw InvalidArgument("the saturation's limits must index (nq,) and (nv,) coordinates");
  return bounds;
}

// One solver: task, inverse, law, space, method and implicit solver, built once from a config
// dict (backend.core_config) and reused for every run or control cycle; with a "saturation"
// entry its steps keep the joint limits as constraints (saturated.hpp).
struct Solver {
  std::shared_ptr<const Model> model;
  ClikLaw law;
  Space space;
  Integrator<ClikLaw> integrator;
  std::unique_ptr<SaturatedLaw> saturated_law;
  std::unique_ptr<SaturatingIntegrator> saturating;

  Solver(const CoreModel& core_model, const nb::dict& config)
      : model(core_model.model),
        law(*model, make_task(config, *model), make_inverse(config, *model), item<double>(config, "alpha")),
        space(*model),
        integrator{Method{item<double>(config, "weight"), item<bool>(config, "implicit")},
                   law,
                   space,
                   item<double>(config, "dt"),
                   SolverKind::fixed_point,
                   IterationRule{},
                   Newton{}} {
    const std::string solver = item<std::string>(config, "solver");
    IterationRule& rule = integrator.rule;
    rule.paper = item<bool>(config, "paper");
    rule.count = item<int>(config, "count");
    rule.tol = item<double>(config, "tol");
    rule.cap = item<int>(config, "cap");
    if (solver == "newton" || solver == "quasi-newton") {
      integrator.solver = solver == "newton" ? SolverKind::newton : SolverKind::quasi_newton;
      Newton& newton = integrator.newton;
      newton.exact = solver == "newton";
      newton.guess_current = item<std::string>(config, "guess") == "current";
      newton.task_residual = item<std::string>(config, "residual") == "task";
      newton.cap = item<int>(config, "newton_cap");
      newton.tol = item<double>(config, "newton_tol");
    } else if (solver != "fixed-point") {
      throw InvalidArgument("the compiled core has no solver " + solver);
    }
    if (config.contains("lower")) {
      space.limited = true;
      space.lower = item<Vector>(config, "lower");
      space.upper = item<Vector>(config, "upper");
      space.max_step = item<Vector>(config, "max_step");
      if (space.lower.size() != model->nq || space.upper.size() != model->nq ||
          (space.max_step.size() != 0 && space.max_step.size() != model->nv))
        throw InvalidArgument("joint limits must have shape (nq,) and velocity limits (nv,)");
    }
    if (config.contains("saturation")) {
      if (space.limited) throw InvalidArgument("the joint limits are either clamped or saturated, not both");
      saturated_law = std::make_unique<SaturatedLaw>(law, make_bounds(item<nb::dict>(config, "saturation"), *model),
                                                     integrator.dt);
      saturating = std::make_unique<SaturatingIntegrator>(
          Integrator<SaturatedLaw>{integrator.method, *saturated_law, space, integrator.dt, integrator.solver,
                                   integrator.rule, integrator.newton},
          *saturated_law);
    }
  }
  Vector q_buffer;

  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  void check_vector(const Vector& v, Eigen::Index size) const {
    if (v.size() != size || !all_finite(v)) throw BadInput("bad input");
  }

  void set_path(const RowMatrix& x_d, const RowMatrix& dx_d) {
    if (x_d.cols() != law.task.value_size || dx_d.cols() != law.task.dim() || x_d.rows() != dx_d.rows() ||
        x_d.rows() < 1)
      throw BadInput("bad path");
    law.x_d = x_d;
    law.dx_d = dx_d;
  }

  // The whole run (simulate.simulate), with the GIL released.
  RunRecords run(const Vector& q0, const RowMatrix& x_d, const RowMatrix& dx_d, double max_error,
                 double max_configuration) {
    check_vector(q0, model->nq);
    set_path(x_d, dx_d);
    nb::gil_scoped_release release;
    const StopRule rule{max_error, max_configuration};
    return saturating ? simulate(*saturating, law, q0, rule) : simulate(integrator, law, q0, rule);
  }

  // One control cycle θ[k] → θ[k+1] (ClikController.step) into `out`; the next sample
  // x_d ⊕ T_s·Δx_d when not given. Arrays come through the buffer protocol (no conversion).
  std::tuple<int, double, double, bool, int, double> step(nb::handle q, nb::handle x_d, nb::handle dx_d,
                                                          nb::handle x_d_next, nb::handle dx_d_next, nb::handle out) {
    const Eigen::Index value_size = law.task.value_size, dim = law.task.dim();
    const FloatBuffer q_in(q, model->nq), x_in(x_d, value_size), dx_in(dx_d, dim);
    FloatBuffer q_out(out, model->nq, true);
    if (law.x_d.rows() != 2 || law.x_d.cols() != value_size || law.dx_d.cols() != dim) {
      law.x_d.resize(2, value_size);
      law.dx_d.resize(2, dim);
    }
    law.x_d.row(0) = x_in.map().transpose();
    law.dx_d.row(0) = dx_in.map().transpose();
    if (!dx_d_next.is_none()) {
      law.dx_d.row(1) = FloatBuffer(dx_d_next, dim).map().transpose();
    } else {
      law.dx_d.row(1) = law.dx_d.row(0);
    }
    if (!x_d_next.is_none()) {
      law.x_d.row(1) = FloatBuffer(x_d_next, value_size).map().transpose();
    } else if (integrator.method.weight > 0.0 || integrator.method.implicit) {  // EE never reads step k+1
      law.x_d.row(1) = law.task.integrate(x_in.map(), integrator.dt * dx_in.map()).transpose();
    }
    q_buffer = q_in.map();
    const StepRecord record = saturating ? saturating->step(q_buffer, 0) : integrator.step(q_buffer, 0);
    q_out.map_mutable() = record.q;
    return {record.iterations, record.alteration, record.ratio, record.converged, record.evaluations,
            record.residual};
  }

  // Joints held at a limit in the last step, (nv,) (clamped ones for the clamp), and its scale.
  std::pair<Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1>, double> last_limits() const {
    Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 1> held = decltype(held)::Zero(model->nv);
    if (saturating) {
      for (Eigen::Index i = 0; i < held.size(); ++i) held[i] = saturating->last_saturated[i];
      return {held, saturating->last_scale};
    }
    if (!space.limited) return {held, 1.0};
    for (Eigen::Index i : space.last_clamped)
      for (pinocchio::JointIndex j = 1; j < model->joints.size(); ++j) {
        const auto& joint = model->joints[j];
        if (joint.nq() == 1 && joint.nv() == 1 && joint.idx_q() == i) held[joint.idx_v()] = 1;
      }
    return {held, space.last_scale};
  }

  // Theorem 1's quantities along the configurations q (K+1, nq) of a run on this path
  // (theorem1.run_bound), with the GIL released.
  RunBound bound_along(const RowMatrix& q, const RowMatrix& x_d, const RowMatrix& dx_d) {
    if (q.cols() != model->nq || q.rows() < 1 || q.rows() > x_d.rows()) throw BadInput("bad trajectory");
    set_path(x_d, dx_d);
    nb::gil_scoped_release release;
    return run_bound(law, q);
  }

  Vector value(const Vector& q) {
    check_vector(q, model->nq);
    return law.evaluate(q).x;
  }
};

nb::dict records_to_dict(RunRecords&& records) {
  nb::dict out;
  out["q"] = std::move(records.q);
  out["x"] = std::move(records.x);
  out["error"] = std::move(records.error);
  out["iterations"] = std::move(records.iterations);
  out["evaluations"] = std::move(records.evaluations);
  out["alteration"] = std::move(records.alteration);
  out["ratio"] = std::move(records.ratio);
  out["residual"] = std::move(records.residual);
  out["converged"] = std::move(records.converged);
  out["clamped"] = std::move(records.clamped);
  out["saturated"] = std::move(records.saturated);
  out["scale"] = std::move(records.scale);
  out["singular_measure"] = std::move(records.singular_measure);
  out["kept"] = records.kept;
  out["recorded_steps"] = records.recorded_steps;
  out["stop"] = static_cast<int>(records.stop);
  out["stop_step"] = records.stop_step;
  out["stop_value"] = records.stop_value;
  out["singular_k"] = records.singular_k;
  return out;
}

// The floor for the bench: N steps of explicit Euler on a 3D position task with the bare
// Pinocchio calls (frame Jacobian, solve JJᵀ w = t, Δθ = Jᵀw, integrate), nothing else.
Vector bare_position_loop(const CoreModel& core_model, long frame_id, const Vector& q0, const RowMatrix& x_d,
                          const RowMatrix& dx_d, double alpha, double dt) {
  const Model& model = *core_model.model;
  Data data(model);
  Matrix6x jacobian = Matrix6x::Zero(6, model.nv);
  Vector q = q0;
  nb::gil_scoped_release release;
  for (Eigen::Index k = 0; k + 1 < x_d.rows(); ++k) {
    pinocchio::computeFrameJacobian(model, data, q, static_cast<pinocchio::FrameIndex>(frame_id),
                                    pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
    const auto linear = jacobian.topRows<3>();
    const Eigen::Vector3d t = dx_d.row(k).transpose() + alpha * (x_d.row(k).transpose() - data.oMf[frame_id].translation());
    const Eigen::Vector3d w = (linear * linear.transpose()).ldlt().solve(t);
    const Vector dq = dt * (linear.transpose() * w);  // evaluated once (integrate reads it per joint)
    q = pinocchio::integrate(model, q, dq);
  }
  return q;
}

}  // namespace clik

NB_MODULE(_core, m) {
  using namespace clik;
  m.doc() = "The compiled CLIK core of clik_pin (see docs/core.md); use it through clik_pin.backend.";
  m.attr("PINOCCHIO_VERSION") = CLIK_PIN_PINOCCHIO_VERSION;

  static nb::exception<BadInput> bad_input(m, "BadInput", PyExc_ValueError);
  nb::register_exception_translator([](const std::exception_ptr& pointer, void*) {
    try {
      std::rethrow_exception(pointer);
    } catch (const SingularJacobian& error) {
      nb::object cls = nb::module_::import_("clik_pin.exceptions").attr("SingularJacobian");
      nb::object instance = cls(error.k < 0 ? nb::none() : nb::cast(error.k), error.measure);
      PyErr_SetObject(cls.ptr(), instance.ptr());
    } catch (const InvalidArgument& error) {
      nb::object cls = nb::module_::import_("clik_pin.exceptions").attr("InvalidArgument");
      nb::object instance = cls(error.what());
      PyErr_SetObject(cls.ptr(), instance.ptr());
    }
  });

  nb::class_<CoreModel>(m, "Model")
      .def(nb::init<const std::string&>(), "serialized"_a, "A model from pin.Model.saveToString().")
      .def_prop_ro("nq", &CoreModel::nq)
      .def_prop_ro("nv", &CoreModel::nv)
      .def_prop_ro("nframes", &CoreModel::nframes);

  nb::class_<Solver>(m, "Solver")
      .def(nb::init<const CoreModel&, const nb::dict&>(), "model"_a, "config"_a)
      .def(
          "run",
          [](Solver& solver, const Vector& q0, const RowMatrix& x_d, const RowMatrix& dx_d, double max_error,
             double max_configuration) {
            return records_to_dict(solver.run(q0, x_d, dx_d, max_error, max_configuration));
          },
          "q0"_a, "x_d"_a, "dx_d"_a, "max_error"_a, "max_configuration"_a, "The whole run; a dict of records.")
      .def("step", &Solver::step, "q"_a, "x_d"_a, "dx_d"_a, "x_d_next"_a.none(), "dx_d_next"_a.none(), "out"_a,
           "One control cycle into out (nq,): (iterations, alteration, ratio, converged, evaluations, residual).")
      .def("value", &Solver::value, "q"_a, "Task value f(q).")
      .def(
          "run_bound",
          [](Solver& solver, const RowMatrix& q, const RowMatrix& x_d, const RowMatrix& dx_d) {
            RunBound bound = solver.bound_along(q, x_d, dx_d);
            nb::dict out;
            out["eta"] = bound.eta;
            out["nu"] = bound.nu;
            out["dtheta_next"] = bound.dtheta_next;
            out["derivative_radius"] = std::move(bound.radius);
            out["derivative_norm"] = std::move(bound.norm);
            return out;
          },
          "q"_a, "x_d"_a, "dx_d"_a, "Theorem 1's quantities along the run's configurations q (K+1, nq).")
      .def("last_limits", &Solver::last_limits,
           "Joints held at a limit in the last step, uint8 (nv,), and its task (or velocity) scale.")
      .def_prop_ro("evaluations", [](const Solver& solver) { return solver.law.evaluations; });

  m.def(
      "run_batch",
      [](std::vector<Solver*> solvers, std::vector<Vector> q0s, std::vector<RowMatrix> x_ds,
         std::vector<RowMatrix> dx_ds, double max_error, double max_configuration) {
        if (q0s.size() != solvers.size() || x_ds.size() != solvers.size() || dx_ds.size() != solvers.size())
          throw InvalidArgument("run_batch needs one q0, x_d and dx_d per solver");
        std::vector<RunRecords> records;
        records.reserve(solvers.size());
        for (std::size_t i = 0; i < solvers.size(); ++i)
          records.push_back(solvers[i]->run(q0s[i], x_ds[i], dx_ds[i], max_error, max_configuration));
        nb::list out;
        for (auto& record : records) out.append(records_to_dict(std::move(record)));
        return out;
      },
      "solvers"_a, "q0s"_a, "x_ds"_a, "dx_ds"_a, "max_error"_a, "max_configuration"_a,
      "Several whole runs in one call, the GIL released during each (distinct solvers only).");

  m.def("bare_position_loop", &bare_position_loop, "model"_a, "frame_id"_a, "q0"_a, "x_d"_a, "dx_d"_a, "alpha"_a,
        "dt"_a, "The bench's floor: explicit Euler on a position task with the bare Pinocchio calls.");
}
