// clik_pin._core: the Python face of the compiled CLIK core (docs/core.md). This unit only
// converts between Python and C++; the numerics compile in their own units (solver.cpp,
// theorem1.cpp, model.cpp, pinocchio_objects.cpp), so the build runs them in parallel.
// clik_pin/backend.py is its only caller.
#include "clik_core/errors.hpp"
#include "clik_core/solver.hpp"

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <string>
#include <vector>

namespace nb = nanobind;
using namespace nb::literals;

namespace clik {
namespace {

// A float64 array read in place through the buffer protocol (any strides), or BadInput: the
// Python checks then convert it or say what is wrong. The solver checks the entries are finite.
struct FloatView {
  Py_buffer view{};

  explicit FloatView(nb::handle object, bool writable = false) {
    const int flags = PyBUF_STRIDES | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(object.ptr(), &view, flags) != 0) {
      PyErr_Clear();
      throw BadInput("not a float64 buffer");
    }
    const std::string format = view.format ? view.format : "";
    const bool is_double = view.itemsize == 8 && (format == "d" || format == "<d" || format == "=d");
    bool regular = is_double && (view.ndim == 1 || view.ndim == 2);
    for (int d = 0; regular && d < view.ndim; ++d) regular = view.strides[d] > 0 && view.strides[d] % 8 == 0;
    if (!regular) {
      PyBuffer_Release(&view);
      throw BadInput("not a float64 vector or matrix");
    }
  }
  ~FloatView() { PyBuffer_Release(&view); }
  FloatView(const FloatView&) = delete;
  FloatView& operator=(const FloatView&) = delete;

  bool is_vector(Eigen::Index size) const { return view.ndim == 1 && view.shape[0] == size && view.strides[0] == 8; }
  Eigen::Map<const Vector> vector() const { return {static_cast<const double*>(view.buf), view.shape[0]}; }
  Eigen::Map<Vector> vector_mutable() { return {static_cast<double*>(view.buf), view.shape[0]}; }
  // The 2-D array as an Eigen matrix over its strides (element (i, j) at i·s0 + j·s1 bytes).
  Eigen::Map<const Matrix, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>> matrix() const {
    return {static_cast<const double*>(view.buf), view.shape[0], view.shape[1],
            Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(view.strides[1] / 8, view.strides[0] / 8)};
  }
};

// A contiguous float64 vector of `size` entries, or BadInput.
struct VectorInput : FloatView {
  VectorInput(nb::handle object, Eigen::Index size, bool writable = false) : FloatView(object, writable) {
    if (!is_vector(size)) throw BadInput("bad vector");
  }
};

// A task value as the caller holds it: its stored form, a float64 vector of value_size read in
// place, or a matrix the task turns into it (Task::value_from_matrix: a 4×4 pose, a 3×3
// rotation, any strides, e.g. pin.SE3.homogeneous); anything else is BadInput.
struct ValueInput : FloatView {
  Vector converted;

  ValueInput(nb::handle object, const Solver& solver) : FloatView(object) {
    if (is_vector(solver.value_size())) return;
    if (view.ndim != 2 || !solver.value_from_matrix(matrix(), converted)) throw BadInput("bad task value");
  }
  VectorRef value() const { return converted.size() ? VectorRef(converted) : VectorRef(vector()); }
};

// A Python float array as a Vector, or InvalidArgument naming who returned what.
Vector returned_vector(const nb::object& out, const char* who) {
  try {
    return nb::cast<Vector>(out);
  } catch (const nb::cast_error&) {
    throw InvalidArgument(std::string(who) + " must return a float array");
  }
}

// `function(args...)` as a Vector, called with the GIL (the returned object is released under it
// too); a clik_pin.exceptions.SingularJacobian it raises becomes the core's own, so a run stops
// (or raises) on it as on a built-in inverse's.
template <typename... Args>
Vector call_back(const char* who, const nb::object& function, Args&&... args) {
  nb::gil_scoped_acquire acquire;
  nb::object out;
  try {
    out = function(std::forward<Args>(args)...);
  } catch (nb::python_error& error) {
    nb::handle singular = nb::module_::import_("clik_pin.exceptions").attr("SingularJacobian");
    if (!error.matches(singular)) throw;
    throw SingularJacobian(-1, nb::cast<double>(error.value().attr("measure")));
  }
  return returned_vector(out, who);
}

// A Python task called back from the core (external.hpp): `function(q)` returns (x, J), and on a
// group of its own `error(x_d, x)` and `integrate(x, v)` give ⊖ and ⊕ (None for a vector task);
// the GIL is taken for each call (a run releases it), and an exception raised in Python
// propagates as that exception.
struct PythonTask : ExternalTask {
  nb::object function, error_function, integrate_function, derivatives_function, error_jacobian_function;

  PythonTask(nb::object function_, nb::object error_, nb::object integrate_, nb::object derivatives_,
             nb::object error_jacobian_)
      : function(std::move(function_)),
        error_function(std::move(error_)),
        integrate_function(std::move(integrate_)),
        derivatives_function(std::move(derivatives_)),
        error_jacobian_function(std::move(error_jacobian_)) {}
  ~PythonTask() override {
    nb::gil_scoped_acquire acquire;
    function.reset();
    error_function.reset();
    integrate_function.reset();
    derivatives_function.reset();
    error_jacobian_function.reset();
  }

  bool has_derivatives() const override { return !derivatives_function.is_none(); }

  std::vector<Matrix> jacobian_derivatives(const Eigen::Ref<const Vector>& q) override {
    nb::gil_scoped_acquire acquire;
    nb::object out = derivatives_function(Vector(q));
    try {
      return nb::cast<std::vector<Matrix>>(out);
    } catch (const nb::cast_error&) {
      throw InvalidArgument("a user task's jacobian_derivatives(data, q) must return a float array (nv, dim, nv)");
    }
  }

  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) override {
    nb::gil_scoped_acquire acquire;
    nb::object out = error_jacobian_function(Vector(x_d), Vector(x), jacobian);
    try {
      return nb::cast<Matrix>(out);
    } catch (const nb::cast_error&) {
      throw InvalidArgument("a user task's error_jacobian(x_d, x, J) must return a float array");
    }
  }

  bool own_group() const override { return !error_function.is_none(); }

  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) override {
    nb::gil_scoped_acquire acquire;
    out = returned_vector(error_function(Vector(x_d), Vector(x)), "a user task's error(x_d, x)");
  }

  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) override {
    nb::gil_scoped_acquire acquire;
    return returned_vector(integrate_function(Vector(x), Vector(v)), "a user task's integrate(x, v)");
  }

  void kinematics(const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian) override {
    nb::gil_scoped_acquire acquire;
    nb::object out = function(Vector(q));
    try {
      auto pair = nb::cast<std::pair<Vector, Matrix>>(out);
      x = std::move(pair.first);
      jacobian = std::move(pair.second);
    } catch (const nb::cast_error&) {
      throw InvalidArgument("an external task's kinematics must return (x, J) as float arrays");
    }
  }
};

// A Python generalized inverse called back from the core (external.hpp): `apply(J, t)` returns
// Δθ, and `apply_at(J, t, q)` (None when the inverse has no term of its own at θ) Δθ at θ.
struct PythonInverse : ExternalInverse {
  nb::object function, at_function;

  PythonInverse(nb::object function_, nb::object at_) : function(std::move(function_)), at_function(std::move(at_)) {}
  ~PythonInverse() override {
    nb::gil_scoped_acquire acquire;
    function.reset();
    at_function.reset();
  }

  Vector apply(const Matrix& jacobian, const Vector& task_vector) override {
    return call_back("a user inverse's apply(J, t)", function, jacobian, task_vector);
  }

  bool uses_configuration() const override { return !at_function.is_none(); }

  Vector apply_at(const Matrix& jacobian, const Vector& task_vector, const Vector& q) override {
    return call_back("a user inverse's apply_at(J, t, q)", at_function, jacobian, task_vector, q);
  }
};

// A Python null-space objective called back from the core: `velocity(q)` returns z, (nv,).
struct PythonObjective : ExternalObjective {
  nb::object function;

  explicit PythonObjective(nb::object function_) : function(std::move(function_)) {}
  ~PythonObjective() override {
    nb::gil_scoped_acquire acquire;
    function.reset();
  }

  Vector velocity(const Vector& q) override {
    return call_back("a null-space objective's velocity(q)", function, q);
  }
};

// A Python callable told of each step of a run: `function(k, q, iterations, alteration, ratio,
// converged, evaluations, residual)`, with the GIL; what it raises ends the run.
struct PythonObserver : StepObserver {
  nb::object function;

  explicit PythonObserver(nb::object function_) : function(std::move(function_)) {}

  void after_step(int k, const StepRecord& step) override {
    nb::gil_scoped_acquire acquire;
    function(k, step.q, step.iterations, step.alteration, step.ratio, step.converged, step.evaluations,
             step.residual);
  }
};

template <typename T>
T item(const nb::dict& config, const char* key) {
  if (!config.contains(key)) throw InvalidArgument(std::string("core configuration lacks '") + key + "'");
  try {
    return nb::cast<T>(config[key]);
  } catch (const nb::cast_error&) {
    throw InvalidArgument(std::string("core configuration: '") + key + "' has the wrong type");
  }
}

// clik_pin.backend.core_config's dict as the typed SolverConfig (config.hpp).
SolverConfig config_from_dict(const nb::dict& config) {
  SolverConfig out;
  out.task = item<std::string>(config, "task");
  out.rows = item<std::vector<long>>(config, "rows");
  if (out.task == "external") {
    auto optional = [&config](const char* key) { return config.contains(key) ? item<nb::object>(config, key) : nb::none(); };
    out.external = std::make_shared<PythonTask>(item<nb::object>(config, "external"), optional("external_error"),
                                                optional("external_integrate"), optional("external_derivatives"),
                                                optional("external_error_jacobian"));
    out.external_size = item<long>(config, "external_size");
    out.external_value_size = config.contains("external_value_size") ? item<long>(config, "external_value_size")
                                                                      : out.external_size;
  } else if (out.task == "stack") {
    for (nb::handle member : item<nb::list>(config, "members")) {
      const nb::dict entry = nb::cast<nb::dict>(member);
      out.members.push_back(MemberConfig{item<std::string>(entry, "task"), item<long>(entry, "frame_id"),
                                         entry.contains("reference_id") ? item<long>(entry, "reference_id") : -1,
                                         item<std::vector<long>>(entry, "rows")});
    }
  } else {
    out.frame_id = item<long>(config, "frame_id");
    if (config.contains("reference_id")) out.reference_id = item<long>(config, "reference_id");
  }
  if (config.contains("row_scale")) out.row_scale = item<Vector>(config, "row_scale");
  if (config.contains("level_sizes")) out.level_sizes = item<std::vector<long>>(config, "level_sizes");
  if (config.contains("level_threshold")) out.level_threshold = item<double>(config, "level_threshold");
  if (config.contains("level_max_damping")) out.level_max_damping = item<double>(config, "level_max_damping");
  out.inverse = item<std::string>(config, "inverse");
  if (out.inverse == "minimum-norm") {
    out.threshold = item<double>(config, "threshold");
  } else if (out.inverse == "damped") {
    out.damping = item<double>(config, "damping");
  } else if (out.inverse == "singularity-robust") {
    out.threshold = item<double>(config, "threshold");
    out.max_damping = item<double>(config, "max_damping");
  } else if (out.inverse == "external") {
    out.external_inverse = std::make_shared<PythonInverse>(
        item<nb::object>(config, "external_inverse"),
        config.contains("external_inverse_at") ? item<nb::object>(config, "external_inverse_at") : nb::none());
  }
  out.objective = item<std::string>(config, "objective");
  if (out.objective == "external") {
    out.external_objective = std::make_shared<PythonObjective>(item<nb::object>(config, "external_objective"));
  } else if (out.objective != "none") {
    out.gain = item<double>(config, "gain");
    out.q_ref = item<Vector>(config, "q_ref");
    out.bounded = item<std::vector<bool>>(config, "bounded");
  }
  if (config.contains("rotation_tolerance")) out.rotation_tolerance = item<double>(config, "rotation_tolerance");
  out.alpha = item<double>(config, "alpha");
  out.weight = item<double>(config, "weight");
  out.implicit = item<bool>(config, "implicit");
  out.dt = item<double>(config, "dt");
  out.solver = item<std::string>(config, "solver");
  out.paper = item<bool>(config, "paper");
  out.count = item<int>(config, "count");
  out.tol = item<double>(config, "tol");
  out.cap = item<int>(config, "cap");
  if (out.solver == "newton" || out.solver == "quasi-newton") {
    out.guess = item<std::string>(config, "guess");
    out.residual = item<std::string>(config, "residual");
    out.newton_cap = item<int>(config, "newton_cap");
    out.newton_tol = item<double>(config, "newton_tol");
  }
  if (config.contains("lower"))
    out.clamp = ClampConfig{item<Vector>(config, "lower"), item<Vector>(config, "upper"),
                            item<Vector>(config, "max_step")};
  if (config.contains("saturation")) {
    const nb::dict saturation = item<nb::dict>(config, "saturation");
    out.saturation = SaturationConfig{item<std::vector<long>>(saturation, "q_index"),
                                      item<std::vector<long>>(saturation, "v_index"),
                                      item<Vector>(saturation, "lower"), item<Vector>(saturation, "upper"),
                                      item<Vector>(saturation, "max_speed")};
  }
  return out;
}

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
  out["level_scale"] = std::move(records.level_scale);
  out["singular_measure"] = std::move(records.singular_measure);
  out["kept"] = records.kept;
  out["recorded_steps"] = records.recorded_steps;
  out["stop"] = static_cast<int>(records.stop);
  out["stop_step"] = records.stop_step;
  out["stop_value"] = records.stop_value;
  out["singular_k"] = records.singular_k;
  return out;
}

using StepTuple = std::tuple<int, double, double, bool, int, double>;

// One control cycle on the caller's arrays, read in place (ClikController.step), with the GIL
// released while the solver steps.
StepTuple step(Solver& solver, nb::handle q, nb::handle x_d, nb::handle dx_d, nb::handle x_d_next,
               nb::handle dx_d_next, nb::handle out) {
  const Eigen::Index dim = solver.dim();
  const VectorInput q_in(q, solver.nq()), dx_in(dx_d, dim);
  const ValueInput x_in(x_d, solver);
  VectorInput q_out(out, solver.nq(), true);
  std::optional<ValueInput> x_next_in;
  std::optional<VectorInput> dx_next_in;
  std::optional<VectorRef> x_next, dx_next;
  if (!x_d_next.is_none()) x_next.emplace(x_next_in.emplace(x_d_next, solver).value());
  if (!dx_d_next.is_none()) dx_next.emplace(dx_next_in.emplace(dx_d_next, dim).vector());
  const VectorRef x_value = x_in.value();
  StepRecord record;
  {
    nb::gil_scoped_release release;
    record = solver.step(q_in.vector(), x_value, dx_in.vector(), x_next ? &*x_next : nullptr,
                         dx_next ? &*dx_next : nullptr, q_out.vector_mutable());
  }
  return {record.iterations, record.alteration, record.ratio, record.converged, record.evaluations,
          record.residual};
}

}  // namespace
}  // namespace clik

NB_MODULE(_core, m) {
  using namespace clik;
  m.doc() = "The compiled CLIK core of clik_pin (see docs/core.md); use it through clik_pin.backend.";
  m.attr("PINOCCHIO_VERSION") = CLIK_PIN_PINOCCHIO_VERSION;

  static nb::exception<BadInput> bad_input(m, "BadInput", PyExc_ValueError);
  static nb::exception<ModelChanged> model_changed(m, "ModelChanged", PyExc_RuntimeError);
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
      .def(nb::init<const std::string&>(), "serialized"_a, "A copy of a model from pin.Model.saveToString().")
      .def_static(
          "borrow",
          [](nb::handle model) -> std::optional<CoreModel> {
            const Model* found = model_in_python_object(model.ptr());
            if (found == nullptr) return std::nullopt;
            PyObject* owner = model.ptr();
            Py_INCREF(owner);
            // The pin.Model object stays alive as long as a solver reads it.
            return CoreModel(std::shared_ptr<const Model>(found,
                                                          [owner](const Model*) {
                                                            nb::gil_scoped_acquire acquire;
                                                            Py_DECREF(owner);
                                                          }),
                             true);
          },
          "model"_a, "The caller's pin.Model itself, read live by the solvers built on it; None if it cannot be.")
      .def_prop_ro("borrowed", [](const CoreModel& core_model) { return core_model.borrowed; })
      .def_prop_ro("nq", &CoreModel::nq)
      .def_prop_ro("nv", &CoreModel::nv)
      .def_prop_ro("nframes", &CoreModel::nframes);

  nb::class_<Solver>(m, "Solver")
      .def(
          "__init__",
          [](Solver* self, const CoreModel& model, const nb::dict& config) {
            new (self) Solver(model, config_from_dict(config));
          },
          "model"_a, "config"_a)
      .def(
          "run",
          [](Solver& solver, const Vector& q0, const RowMatrix& x_d, const RowMatrix& dx_d, double max_error,
             double max_configuration, nb::object observer) {
            std::optional<PythonObserver> watching;
            if (!observer.is_none()) watching.emplace(std::move(observer));
            RunRecords records;
            {
              nb::gil_scoped_release release;
              records = solver.run(q0, x_d, dx_d, max_error, max_configuration, watching ? &*watching : nullptr);
            }
            return records_to_dict(std::move(records));
          },
          "q0"_a, "x_d"_a, "dx_d"_a, "max_error"_a, "max_configuration"_a, "observer"_a = nb::none(),
          "The whole run; a dict of records. observer(k, q, iterations, alteration, ratio, converged, "
          "evaluations, residual) is called after each step.")
      .def("step", &step, "q"_a, "x_d"_a, "dx_d"_a, "x_d_next"_a.none(), "dx_d_next"_a.none(), "out"_a,
           "One control cycle into out (nq,): (iterations, alteration, ratio, converged, evaluations, residual).")
      .def("value", &Solver::value, "q"_a, "Task value f(q).")
      // the components one at a time (the tests' per-component oracle, clik_pin.reference)
      .def("task_kinematics", &Solver::task_kinematics, "q"_a, "(f(q), J(q)).")
      .def("task_error", &Solver::task_error, "x_d"_a, "x"_a, "e = x_d ⊖ x (eq. 8).")
      .def("task_integrate", &Solver::task_integrate, "x"_a, "v"_a, "x ⊕ v.")
      .def("task_error_jacobian", &Solver::task_error_jacobian, "x_d"_a, "x"_a, "jacobian"_a,
           "∂e/∂θ at fixed x_d, (dim, nv).")
      .def("task_jacobian_derivatives", &Solver::task_jacobian_derivatives, "q"_a,
           "∂J/∂θ_i for each tangent direction i: a list of nv (dim, nv) matrices.")
      .def("inverse_apply", &Solver::inverse_apply, "jacobian"_a, "task_vector"_a, "q"_a,
           "Δθ = J#·t at q (with task priority's null-space term), eq. (9).")
      .def("saturation_apply", &Solver::saturation_apply, "jacobian"_a, "task_vector"_a, "lower"_a, "upper"_a,
           "The SNS saturation (Δθ, held, s, critical) of J·Δθ = s·t in [lower, upper].")
      .def("law_velocity", &Solver::law_velocity, "q"_a, "x_d"_a, "dx_d"_a, "lower"_a = Vector(),
           "upper"_a = Vector(), "Δθ(q) of eq. (9) at one sample; saturated into [lower, upper] when given.")
      .def("law_velocity_jacobian", &Solver::law_velocity_jacobian, "q"_a, "x_d"_a, "dx_d"_a, "exact"_a,
           "lower"_a = Vector(), "upper"_a = Vector(),
           "∂Δθ/∂θ at one sample, (nv, nv): eq. (26) (exact) or −αJ#J; the saturated law's when a box is given.")
      .def(
          "run_bound",
          [](Solver& solver, const RowMatrix& q, const RowMatrix& x_d, const RowMatrix& dx_d) {
            RunBound bound;
            {
              nb::gil_scoped_release release;
              bound = solver.bound_along(q, x_d, dx_d);
            }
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
      .def_prop_ro("evaluations", &Solver::evaluations);

  m.def(
      "run_batch",
      [](std::vector<Solver*> solvers, std::vector<Vector> q0s, std::vector<RowMatrix> x_ds,
         std::vector<RowMatrix> dx_ds, double max_error, double max_configuration) {
        if (q0s.size() != solvers.size() || x_ds.size() != solvers.size() || dx_ds.size() != solvers.size())
          throw InvalidArgument("run_batch needs one q0, x_d and dx_d per solver");
        std::vector<RunRecords> records;
        records.reserve(solvers.size());
        {
          nb::gil_scoped_release release;
          for (std::size_t i = 0; i < solvers.size(); ++i)
            records.push_back(solvers[i]->run(q0s[i], x_ds[i], dx_ds[i], max_error, max_configuration));
        }
        nb::list out;
        for (auto& record : records) out.append(records_to_dict(std::move(record)));
        return out;
      },
      "solvers"_a, "q0s"_a, "x_ds"_a, "dx_ds"_a, "max_error"_a, "max_configuration"_a,
      "Several whole runs in one call, the GIL released during them (distinct solvers only).");

  m.def(
      "bare_position_loop",
      [](const CoreModel& model, long frame_id, const Vector& q0, const RowMatrix& x_d, const RowMatrix& dx_d,
         double alpha, double dt) {
        nb::gil_scoped_release release;
        return bare_position_loop(model, frame_id, q0, x_d, dx_d, alpha, dt);
      },
      "model"_a, "frame_id"_a, "q0"_a, "x_d"_a, "dx_d"_a, "alpha"_a, "dt"_a,
      "The bench's floor: explicit Euler on a position task with the bare Pinocchio calls.");
}
