// clik_pin._core: the Python face of the compiled CLIK core (docs/core.md). This unit only
// converts between Python and C++; the numerics compile in their own units (solver.cpp,
// theorem1.cpp, model.cpp, pinocchio_objects.cpp), so the build runs them in parallel.
// clik_pin/backend.py is its only caller.
#include "clik_core/errors.hpp"
#include "clik_core/inverse.hpp"
#include "clik_core/solver.hpp"
#include "clik_core/tasks.hpp"

#include <nanobind/eigen/dense.h>
#include <nanobind/nanobind.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/pair.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>
#include <nanobind/trampoline.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace nb = nanobind;
using namespace nb::literals;

namespace clik {
namespace {

// A float64 array read in place through the buffer protocol (positive strides, whole elements).
// The solver checks the entries are finite.
struct FloatView {
  Py_buffer view{};
  bool opened = false;

  FloatView() = default;
  FloatView(nb::handle object, bool writable) {
    if (!open(object, writable)) throw BadInput("not a float64 vector or matrix");
  }
  ~FloatView() {
    if (opened) PyBuffer_Release(&view);
  }
  FloatView(const FloatView&) = delete;
  FloatView& operator=(const FloatView&) = delete;

  // Whether `object` is a float64 vector or matrix, now viewed (false, and no Python error set, otherwise).
  bool open(nb::handle object, bool writable = false) {
    const int flags = PyBUF_STRIDES | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(object.ptr(), &view, flags) != 0) {
      PyErr_Clear();
      return false;
    }
    const char* format = view.format ? view.format : "";  // no std::string: this runs on every control cycle
    const bool is_double = view.itemsize == 8 && (std::strcmp(format, "d") == 0 || std::strcmp(format, "<d") == 0 ||
                                                  std::strcmp(format, "=d") == 0);
    bool regular = is_double && (view.ndim == 1 || view.ndim == 2);
    for (int d = 0; regular && d < view.ndim; ++d) regular = view.strides[d] > 0 && view.strides[d] % 8 == 0;
    if (!regular) PyBuffer_Release(&view);
    opened = regular;
    return regular;
  }
  bool is_vector(Eigen::Index size) const { return view.ndim == 1 && view.shape[0] == size && view.strides[0] == 8; }
  Eigen::Map<const Vector> vector() const { return {static_cast<const double*>(view.buf), view.shape[0]}; }
  Eigen::Map<Vector> vector_mutable() { return {static_cast<double*>(view.buf), view.shape[0]}; }
  // The 2-D array as an Eigen matrix over its strides (element (i, j) at i·s0 + j·s1 bytes).
  Eigen::Map<const Matrix, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>> matrix() const {
    return {static_cast<const double*>(view.buf), view.shape[0], view.shape[1],
            Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>(view.strides[1] / 8, view.strides[0] / 8)};
  }
};

// A Python number as a double, or false (no Python error left set).
bool number(PyObject* item, double& out) {
  out = PyFloat_AsDouble(item);
  if (out == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    return false;
  }
  return true;
}

// The numbers of an input that cannot be read in place, copied into `out` (a vector as one
// column): a float32 or float64 buffer of one or two dimensions with any strides, or a list or
// tuple of numbers or of equal rows of numbers. Returns its dimensions (1 or 2), or 0 for
// anything else (the Python checks then convert it or name the problem).
int copy_numbers(nb::handle object, Matrix& out) {
  PyObject* o = object.ptr();
  if (PyList_Check(o) || PyTuple_Check(o)) {
    const Py_ssize_t rows = PySequence_Fast_GET_SIZE(o);
    PyObject** items = PySequence_Fast_ITEMS(o);
    if (rows == 0) return 0;
    const bool nested = PyList_Check(items[0]) || PyTuple_Check(items[0]);
    const Py_ssize_t cols = nested ? PySequence_Fast_GET_SIZE(items[0]) : 1;
    out.resize(rows, cols);
    for (Py_ssize_t i = 0; i < rows; ++i) {
      if (!nested) {
        if (!number(items[i], out(i, 0))) return 0;
        continue;
      }
      PyObject* row = items[i];
      if (!(PyList_Check(row) || PyTuple_Check(row)) || PySequence_Fast_GET_SIZE(row) != cols) return 0;
      for (Py_ssize_t j = 0; j < cols; ++j)
        if (!number(PySequence_Fast_ITEMS(row)[j], out(i, j))) return 0;
    }
    return nested ? 2 : 1;
  }
  if (!PyObject_CheckBuffer(o)) return 0;
  Py_buffer view{};
  if (PyObject_GetBuffer(o, &view, PyBUF_STRIDES | PyBUF_FORMAT) != 0) {
    PyErr_Clear();
    return 0;
  }
  std::string format = view.format ? view.format : "B";
  if (!format.empty() && (format[0] == '<' || format[0] == '=' || format[0] == '@')) format.erase(0, 1);
  const bool single = format == "f" && view.itemsize == 4, twice = format == "d" && view.itemsize == 8;
  const int ndim = view.ndim;
  if (!(single || twice) || ndim < 1 || ndim > 2) {
    PyBuffer_Release(&view);
    return 0;
  }
  out.resize(view.shape[0], ndim == 2 ? view.shape[1] : 1);
  for (Eigen::Index i = 0; i < out.rows(); ++i)
    for (Eigen::Index j = 0; j < out.cols(); ++j) {
      const char* at = static_cast<const char*>(view.buf) + i * view.strides[0] + (ndim == 2 ? j * view.strides[1] : 0);
      if (single) {
        float value;
        std::memcpy(&value, at, sizeof value);
        out(i, j) = value;
      } else {
        std::memcpy(&out(i, j), at, sizeof(double));
      }
    }
  PyBuffer_Release(&view);
  return ndim;
}

// A vector of `size` entries: a contiguous float64 one read in place, or copied from what
// copy_numbers reads (a float32 array, a strided view, a list or tuple); with `motion`, also a
// pin.Motion of a 6-row task as the (linear, angular) 6-vector it wraps (the caller has put it
// in the task's frame: the controller hands the core a pin.Motion only with
// velocity_frame=pin.LOCAL). Anything else is BadInput.
struct VectorInput {
  FloatView view;
  Vector copy;
  bool in_place = false;

  VectorInput(nb::handle object, Eigen::Index size, bool motion = false) {
    PyObject* o = object.ptr();
    const bool buffer = PyObject_CheckBuffer(o);
    in_place = buffer && view.open(object) && view.is_vector(size);
    if (in_place) return;
    Eigen::Matrix<double, 6, 1> twist;
    if (motion && !buffer && size == 6 && motion_in_python_object(o, twist)) {
      copy = twist;
      return;
    }
    Matrix numbers;
    if (copy_numbers(object, numbers) != 1 || numbers.rows() != size) throw BadInput("bad vector");
    copy = numbers.col(0);
  }
  VectorRef vector() const { return in_place ? VectorRef(view.vector()) : VectorRef(copy); }
};

// The caller's output: a contiguous, writable float64 vector of `size` entries, or BadInput.
struct OutputVector : FloatView {
  OutputVector(nb::handle object, Eigen::Index size) : FloatView(object, true) {
    if (!is_vector(size)) throw BadInput("bad vector");
  }
};

// A task value as the caller holds it: its stored form, a float64 vector of value_size read in
// place; a matrix the task turns into it (Task::value_from_matrix: a 4×4 pose, a 3×3 rotation,
// any strides); a pin.SE3 or pin.Quaternion, read as the C++ object it wraps
// (pinocchio_objects.cpp) and turned into it the same way; or either form as a float32 array, a
// strided view or a (nested) list, copied. Anything else is BadInput.
struct ValueInput {
  FloatView view;
  Vector converted;
  bool in_place = false;

  ValueInput(nb::handle object, const Solver& solver) {
    PyObject* o = object.ptr();
    const bool buffer = PyObject_CheckBuffer(o);
    if (buffer && view.open(object)) {
      in_place = view.is_vector(solver.value_size());
      if (in_place) return;
      if (view.view.ndim == 2) {
        if (solver.value_from_matrix(view.matrix(), converted)) return;
        throw BadInput("bad task value");
      }
    }
    Eigen::Matrix4d homogeneous;
    Eigen::Matrix3d rotation;
    if (!buffer && se3_in_python_object(o, homogeneous)) {
      if (solver.value_from_matrix(homogeneous, converted)) return;
      throw BadInput("bad task value");
    }
    if (!buffer && quaternion_in_python_object(o, rotation)) {
      if (solver.value_from_matrix(rotation, converted)) return;
      throw BadInput("bad task value");
    }
    Matrix numbers;
    const int ndim = copy_numbers(object, numbers);
    if (ndim == 1 && numbers.rows() == solver.value_size()) {
      converted = numbers.col(0);
      return;
    }
    if (ndim == 2 && solver.value_from_matrix(numbers, converted)) return;
    throw BadInput("bad task value");
  }
  VectorRef value() const { return in_place ? VectorRef(view.vector()) : VectorRef(converted); }
};

// A clik_pin.exceptions.SingularJacobian raised in Python as the core's own, so that a run stops
// (or raises) on it as on a built-in inverse's; any other Python exception propagates as itself.
[[noreturn]] void rethrow_python(nb::python_error& error) {
  nb::handle singular = nb::module_::import_("clik_pin.exceptions").attr("SingularJacobian");
  if (!error.matches(singular)) throw;
  throw SingularJacobian(-1, nb::cast<double>(error.value().attr("measure")));
}

// A Python override the core calls: the ticket finds it (nanobind caches the lookup per class)
// and holds the GIL while it lives (a run releases it), so the arguments and the result are
// made and read under it.
struct Override {
  nb::detail::ticket ticket;

  Override(const nb::detail::trampoline& self, const char* method)
      : ticket(self, method, nb::detail::str_hash(method), true) {}

  // The call with `args`, its result read as a `Result`, or InvalidArgument "`who` must return `what`".
  template <typename Result, typename... Args>
  Result call(const char* who, const char* what, Args&&... args) {
    nb::object out;
    try {
      out = ticket.self.attr(ticket.key)(std::forward<Args>(args)...);
    } catch (nb::python_error& error) {
      rethrow_python(error);
    }
    try {
      return nb::cast<Result>(out);
    } catch (const nb::cast_error&) {
      throw InvalidArgument(std::string(who) + " must return " + what);
    }
  }
};

// clik_pin._core.TaskBase, which clik_pin.tasks.Task derives from: the core calls a Python task's
// kinematics(data, q) -> (x, J) and jacobian_derivatives(data, q) on a pin.Data of the object's
// own (made from its .model at the first call, beside its Python state: not pickled), and on a
// group of its own (ExternalTask::on_own_group) its error(x_d, x), integrate(x, v) and
// error_jacobian(x_d, x, J).
struct TaskTrampoline : ExternalTask {
  NB_TRAMPOLINE(ExternalTask);
  nb::object workspace;

  // The object's pin.Data, with the GIL held (inside an Override).
  nb::handle data() {
    if (!workspace.is_valid()) {
      nb::handle self = nb_trampoline.base();
      if (!nb::hasattr(self, "model"))
        throw InvalidArgument("a task needs its pinocchio model as .model (clik_pin.tasks.Task.__init__ sets it)");
      workspace = self.attr("model").attr("createData")();
    }
    return workspace;
  }

  void kinematics(const Eigen::Ref<const Vector>& q, Vector& x, Matrix& jacobian) override {
    Override method(nb_trampoline, "kinematics");
    auto pair = method.call<std::pair<Vector, Matrix>>("a task's kinematics(data, q)", "(x, J) as float arrays",
                                                       data(), Vector(q));
    x = std::move(pair.first);
    jacobian = std::move(pair.second);
  }
  std::vector<Matrix> jacobian_derivatives(const Eigen::Ref<const Vector>& q) override {
    Override method(nb_trampoline, "jacobian_derivatives");
    return method.call<std::vector<Matrix>>("a user task's jacobian_derivatives(data, q)",
                                            "a float array (nv, dim, nv)", data(), Vector(q));
  }
  void error(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x, Vector& out) override {
    out = Override(nb_trampoline, "error").call<Vector>("a user task's error(x_d, x)", "a float array", Vector(x_d),
                                                        Vector(x));
  }
  Vector integrate(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& v) override {
    return Override(nb_trampoline, "integrate")
        .call<Vector>("a user task's integrate(x, v)", "a float array", Vector(x), Vector(v));
  }
  Matrix error_jacobian(const Eigen::Ref<const Vector>& x_d, const Eigen::Ref<const Vector>& x,
                        const Matrix& jacobian) override {
    return Override(nb_trampoline, "error_jacobian")
        .call<Matrix>("a user task's error_jacobian(x_d, x, J)", "a float array", Vector(x_d), Vector(x), jacobian);
  }
};

// clik_pin._core.InverseBase, which clik_pin.inverse.GeneralizedInverse derives from: the core
// calls a Python inverse's apply(J, t) and, when it has a term of its own at θ
// (ExternalInverse::at_configuration), apply_at(J, t, q).
struct InverseTrampoline : ExternalInverse {
  NB_TRAMPOLINE(ExternalInverse);

  Vector apply(const Matrix& jacobian, const Vector& task_vector) override {
    return Override(nb_trampoline, "apply")
        .call<Vector>("a user inverse's apply(J, t)", "a float array", jacobian, task_vector);
  }
  Vector apply_at(const Matrix& jacobian, const Vector& task_vector, const Vector& q) override {
    return Override(nb_trampoline, "apply_at")
        .call<Vector>("a user inverse's apply_at(J, t, q)", "a float array", jacobian, task_vector, q);
  }
};

// clik_pin._core.ObjectiveBase, which clik_pin.inverse.NullSpaceObjective derives from: the
// core calls a Python objective's velocity(q) -> z, (nv,).
struct ObjectiveTrampoline : ExternalObjective {
  NB_TRAMPOLINE(ExternalObjective);

  Vector velocity(const Vector& q) override {
    return Override(nb_trampoline, "velocity").call<Vector>("a null-space objective's velocity(q)", "a float array", q);
  }
};

// The Python objects a solver calls back (its task or a stack's, its inverse, its objective):
// held by the solver's Python object (HeldSolver), where the garbage collector sees them.
using HeldObjects = std::vector<nb::object>;

// The C++ object inside a Python instance of a bound base class, for the solver built on it; the
// Python object goes into `keep`, which keeps it alive as long as the solver.
template <typename Base>
std::shared_ptr<Base> held(const nb::object& object, const char* what, HeldObjects& keep) {
  Base* pointer = nullptr;
  if (!nb::try_cast<Base*>(object, pointer) || pointer == nullptr)
    throw InvalidArgument(std::string("core configuration: not a ") + what);
  keep.push_back(object);
  return std::shared_ptr<Base>(pointer, [](Base*) {});
}

// The solver as Python holds it (clik_pin._core.Solver): with the Python objects it calls back,
// visited by its tp_traverse, so that a cycle through them (e.g. a task that keeps the
// controller running it) is one the collector can see and break (by clearing the Python objects
// in it; the solver itself is then freed by its reference count).
struct HeldSolver : Solver {
  HeldObjects held;

  HeldSolver(const CoreModel& model, const SolverConfig& config, HeldObjects objects)
      : Solver(model, config), held(std::move(objects)) {}
};

// tp_traverse of a bound type whose C++ object keeps Python objects in `held`.
template <typename Holder>
int held_traverse(PyObject* self, visitproc visit, void* arg) {
  Py_VISIT(Py_TYPE(self));
  if (!nb::inst_ready(self)) return 0;  // between __new__ and a finished __init__
  for (const nb::object& object : nb::inst_ptr<Holder>(self)->held) Py_VISIT(object.ptr());
  return 0;
}

PyType_Slot solver_slots[] = {{Py_tp_traverse, reinterpret_cast<void*>(held_traverse<HeldSolver>)}, {0, nullptr}};

// A task as Python holds it (clik_pin._core.Task): one kind, masked, or a stack, with the Python
// objects whose C++ parts it uses (bound kinds, a user's tasks), visited by its tp_traverse as
// a solver's are. A solver built on it runs on a copy and holds the same objects.
struct BoundTask {
  BoundTask(Task task_, HeldObjects held_) : task(std::move(task_)), held(std::move(held_)) {}

  Task task;
  HeldObjects held;
  // The Pinocchio workspace of the component methods, made at the first call on a model and again
  // when they are called on another model (or one whose joints or frames changed).
  std::unique_ptr<Data> data;
  const Model* data_model = nullptr;
  int data_sizes[4] = {0, 0, 0, 0};  // njoints, nframes, nq, nv of the model it was made for

  Data& workspace(const Model& model) {
    const int sizes[4] = {model.njoints, model.nframes, model.nq, model.nv};
    if (!data || data_model != &model || !std::equal(sizes, sizes + 4, data_sizes)) {
      data = std::make_unique<Data>(model);
      data_model = &model;
      std::copy(sizes, sizes + 4, data_sizes);
    }
    return *data;
  }
};

PyType_Slot task_slots[] = {{Py_tp_traverse, reinterpret_cast<void*>(held_traverse<BoundTask>)}, {0, nullptr}};

// J# as the law applies it, as Python holds it (clik_pin._core.Inverse): with the Python objects
// of its primary inverse and objective (bound kinds, or a user's, called back).
struct BoundInverse {
  Inverse inverse;
  HeldObjects held;
};

PyType_Slot inverse_slots[] = {{Py_tp_traverse, reinterpret_cast<void*>(held_traverse<BoundInverse>)}, {0, nullptr}};

// The law (8)-(9) as Python holds it (clik_pin._core.ClikLaw): with the Python objects of its task
// and inverse, as a solver holds them.
struct BoundLaw {
  LawAtSample law;
  HeldObjects held;
};

PyType_Slot law_slots[] = {{Py_tp_traverse, reinterpret_cast<void*>(held_traverse<BoundLaw>)}, {0, nullptr}};

// InvalidArgument unless `part` (a Task, an objective: what has check(model)) runs on `model` and
// q is one of its configurations.
template <typename Part>
void checked_configuration(const Part& part, const CoreModel& model, const Vector& q) {
  part.check(*model.model);
  if (q.size() != model.nq()) throw InvalidArgument("q must have shape (" + std::to_string(model.nq()) + ",)");
}

// InvalidArgument unless the row weights and priority levels of `inverse`, where it has them, are
// for the `rows` rows of the J it is applied to.
void checked_rows(const Inverse& inverse, Eigen::Index rows) {
  if (!inverse.covers_rows(rows))
    throw InvalidArgument("a stack's row weights and levels must cover the " + std::to_string(rows) + " rows of J");
}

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

// A solver's typed configuration (config.hpp) from the bound objects clik_pin.backend.core_config
// gives; the Python objects they use go into `keep`, which the solver holds.
SolverConfig solver_config(const BoundTask& task, const BoundInverse& inverse, double alpha, const Method& method,
                           double dt, const nb::object& solver, const nb::object& limits, double rotation_tolerance,
                           HeldObjects& keep) {
  SolverConfig out;
  out.task = std::make_shared<const Task>(task.task);
  keep.insert(keep.end(), task.held.begin(), task.held.end());
  out.inverse = std::make_shared<const Inverse>(inverse.inverse);
  keep.insert(keep.end(), inverse.held.begin(), inverse.held.end());
  out.alpha = alpha;
  out.method = method;
  out.dt = dt;
  if (!solver.is_none()) {
    if (!nb::isinstance<ImplicitSolver>(solver))
      throw InvalidArgument("a solver's implicit solver is a clik_pin._core.FixedPoint, Newton, QuasiNewton or None");
    out.solver = held<ImplicitSolver>(solver, "clik_pin._core solver", keep);
  }
  if (nb::isinstance<ClampLimits>(limits))
    out.clamp = nb::cast<ClampLimits>(limits);
  else if (nb::isinstance<SaturationLimits>(limits))
    out.saturation = nb::cast<SaturationLimits>(limits);
  else if (!limits.is_none())
    throw InvalidArgument("a solver's limits are a clik_pin._core.ClampLimits, a SaturationLimits or None");
  out.rotation_tolerance = rotation_tolerance;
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

// One control cycle on the caller's arrays, read in place (ClikController.step), with the GIL
// released while the solver steps; what it did goes into `cycle`.
void step(Solver& solver, nb::handle q, nb::handle x_d, nb::handle dx_d, nb::handle x_d_next, nb::handle dx_d_next,
          nb::handle out, CycleData& cycle) {
  const Eigen::Index dim = solver.dim();
  const VectorInput q_in(q, solver.nq()), dx_in(dx_d, dim, true);
  const ValueInput x_in(x_d, solver);
  OutputVector q_out(out, solver.nq());
  std::optional<ValueInput> x_next_in;
  std::optional<VectorInput> dx_next_in;
  std::optional<VectorRef> x_next, dx_next;
  if (!x_d_next.is_none()) x_next.emplace(x_next_in.emplace(x_d_next, solver).value());
  if (!dx_d_next.is_none()) dx_next.emplace(dx_next_in.emplace(dx_d_next, dim, true).vector());
  const VectorRef x_value = x_in.value();
  nb::gil_scoped_release release;
  solver.step(q_in.vector(), x_value, dx_in.vector(), x_next ? &*x_next : nullptr, dx_next ? &*dx_next : nullptr,
              q_out.vector_mutable(), cycle);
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

  // The base classes a Python task, inverse or null-space objective derives from (through
  // clik_pin.tasks.Task, clik_pin.inverse.GeneralizedInverse and NullSpaceObjective): a solver
  // built on one calls its Python methods (the trampolines above), under the same integrator,
  // solvers and limits as the built-in ones.
  nb::class_<ExternalTask, TaskTrampoline>(m, "TaskBase",
                                           "Base of clik_pin.tasks.Task: the core calls kinematics(data, q) -> (x, J), "
                                           "jacobian_derivatives(data, q), error, integrate and error_jacobian.")
      .def(nb::init<>());
  nb::class_<ExternalInverse, InverseTrampoline>(m, "InverseBase",
                                                 "Base of clik_pin.inverse.GeneralizedInverse: the core calls "
                                                 "apply(J, t) and apply_at(J, t, q).")
      .def(nb::init<>());
  nb::class_<ExternalObjective, ObjectiveTrampoline>(m, "ObjectiveBase",
                                                     "Base of clik_pin.inverse.NullSpaceObjective: the core calls "
                                                     "velocity(q).")
      .def(nb::init<>());

  // The built-in kinds of generalized inverse J# of eq. (9) (inverse.hpp), each Δθ = J#·t by
  // apply(J, t); each class of clik_pin.inverse builds its own (core_inverse()).
  nb::class_<GeneralizedInverse>(m, "GeneralizedInverse", "A built-in generalized inverse J# of eq. (9).")
      .def(
          "apply",
          [](const GeneralizedInverse& inverse, const Matrix& jacobian, const Vector& task_vector) {
            if (jacobian.rows() != task_vector.size()) throw InvalidArgument("apply needs J (m, n) and t (m,)");
            return inverse.apply(jacobian, task_vector);
          },
          "jacobian"_a, "task_vector"_a, "Δθ = J#·t, (nv,), for J (dim, nv) and t (dim,).");
  nb::class_<MinimumNorm, GeneralizedInverse>(m, "MinimumNorm",
                                              "Jᵀ(JJᵀ)⁻¹t (J⁻¹t when square); singular below `threshold` of "
                                              "the Hadamard ratio of J·Jᵀ.")
      .def(nb::init<double>(), "threshold"_a = SINGULARITY_THRESHOLD);
  nb::class_<DampedLeastSquares, GeneralizedInverse>(m, "DampedLeastSquares", "Jᵀ(JJᵀ + λ²I)⁻¹t.")
      .def(nb::init<double>(), "damping"_a);
  nb::class_<SingularityRobust, GeneralizedInverse>(m, "SingularityRobust",
                                                    "Damped by λ² = λ_max²(1 − (σ_min/ε)²) below σ_min = ε.")
      .def(nb::init<double, double>(), "threshold"_a, "max_damping"_a);

  // Task priority's null-space velocity z(θ) (inverse.hpp): Posture pulls the coordinates that
  // `bounded` marks towards q_ref (all for clik_pin.inverse.Posture, the limited ones for JointCentering).
  nb::class_<NullSpaceObjective>(m, "NullSpaceObjective", "A built-in null-space objective z(θ) of task priority.");
  nb::class_<Posture, NullSpaceObjective>(m, "Posture", "z = gain·(θ_ref ⊖ θ) on the coordinates `bounded` marks.")
      .def(nb::init<double, Vector, std::vector<bool>>(), "gain"_a, "q_ref"_a, "bounded"_a)
      .def(
          "velocity",
          [](const Posture& posture, const CoreModel& model, const Vector& q) {
            checked_configuration(posture, model, q);
            return posture.velocity(*model.model, q);
          },
          "model"_a, "q"_a, "z(θ), (nv,), on `model` (a clik_pin._core.Model).");

  // J# of eq. (9) as the law applies it (inverse.hpp's Inverse): one primary inverse (a bound kind
  // or the user's), a stack's row weights √w and priority levels, task priority's objective z(θ);
  // clik_pin.inverse.core_law_inverse builds one from clik_pin.inverse's classes.
  nb::class_<BoundInverse>(m, "Inverse", nb::type_slots(inverse_slots),
                           "J# as the law applies it: a primary inverse, a stack's weights and levels, an objective.")
      .def(
          "__init__",
          [](BoundInverse* self, const nb::object& primary, const nb::object& objective, const Vector& row_scale,
             const std::vector<long>& level_sizes, double level_threshold, double level_max_damping,
             bool user_apply_at) {
            HeldObjects keep;
            Inverse inverse;
            if (nb::isinstance<GeneralizedInverse>(primary)) {  // a built-in kind
              inverse.primary = held<GeneralizedInverse>(primary, "clik_pin._core inverse", keep);
            } else {  // the user's, called back through its trampoline
              std::shared_ptr<ExternalInverse> external =
                  held<ExternalInverse>(primary, "clik_pin.inverse.GeneralizedInverse", keep);
              external->at_configuration = user_apply_at;
              inverse.primary = std::make_shared<UserInverse>(std::move(external));
            }
            if (nb::isinstance<NullSpaceObjective>(objective))  // a built-in one
              inverse.objective = held<NullSpaceObjective>(objective, "clik_pin._core objective", keep);
            else if (!objective.is_none())  // the user's, called back
              inverse.objective = std::make_shared<UserObjective>(
                  held<ExternalObjective>(objective, "clik_pin.inverse.NullSpaceObjective", keep));
            for (long size : level_sizes) {
              if (size < 1) throw InvalidArgument("a priority level needs at least one row");
              inverse.level_sizes.push_back(size);
            }
            if (!(row_scale.array() > 0.0).all() || !all_finite(row_scale))
              throw InvalidArgument("a stack's row weights must be finite and > 0");
            inverse.row_scale = row_scale;
            inverse.level_threshold = level_threshold;
            inverse.level_damping = level_max_damping;
            new (self) BoundInverse{std::move(inverse), std::move(keep)};
          },
          "primary"_a, "objective"_a = nb::none(), "row_scale"_a = Vector(), "level_sizes"_a = std::vector<long>(),
          "level_threshold"_a = 0.05, "level_max_damping"_a = 0.05, "user_apply_at"_a = false,
          "`primary` (a clik_pin._core.GeneralizedInverse, or the user's clik_pin.inverse.GeneralizedInverse, "
          "whose apply_at(J, t, q) is called when `user_apply_at`); task priority's `objective`; a stack's "
          "row weights √w (empty: all 1) and priority levels (rows per level, highest first; lower levels "
          "singularity-robust with `level_threshold` and `level_max_damping`).")
      .def(
          "apply",
          [](const BoundInverse& self, const CoreModel& model, const Matrix& jacobian, const Vector& task_vector,
             const Vector& q) {
            if (jacobian.rows() != task_vector.size() || jacobian.cols() != model.nv() || q.size() != model.nq())
              throw InvalidArgument("apply needs J (m, nv), t (m,) and q (nq,) of the model");
            checked_rows(self.inverse, jacobian.rows());
            if (self.inverse.objective) self.inverse.objective->check(*model.model);
            return self.inverse.apply_at(*model.model, jacobian, task_vector, q);
          },
          "model"_a, "jacobian"_a, "task_vector"_a, "q"_a,
          "Δθ = J#·t at q, (nv,), with task priority's (I − J#J)·z(θ), eq. (9).")
      .def(
          "apply",
          [](const BoundInverse& self, const Matrix& jacobian, const Vector& task_vector) {
            if (jacobian.rows() != task_vector.size()) throw InvalidArgument("apply needs J (m, n) and t (m,)");
            checked_rows(self.inverse, jacobian.rows());
            if (self.inverse.objective)
              throw InvalidArgument("task priority's objective needs the configuration: apply(model, J, t, q)");
            return self.inverse.apply(jacobian, task_vector);
          },
          "jacobian"_a, "task_vector"_a,
          "Δθ = J#·t, (n,), with a stack's row weights and priority levels (no objective), eq. (9).");

  // A task as the law sees it (tasks.hpp's Task): one kind masked to some of its rows, a user's
  // task, or a stack of such tasks, for the models of tangent dimension nv; what a solver is
  // built on (clik_pin.backend.core_task builds one from clik_pin.tasks' classes), with the
  // component methods of a kind.
  nb::class_<BoundTask>(m, "Task", nb::type_slots(task_slots),
                        "A task as the law sees it: one kind, masked to some rows, a user's task, or a stack.")
      .def(
          "__init__",
          [](BoundTask* self, const nb::object& function, const std::vector<long>& rows, int nv) {
            HeldObjects keep;
            std::shared_ptr<const TaskFunction> kind = held<TaskFunction>(function, "clik_pin._core task kind", keep);
            const std::vector<Eigen::Index> mask(rows.begin(), rows.end());
            new (self) BoundTask{Task(kind, mask, nv, std::string(kind->kind()) + " task"), std::move(keep)};
          },
          "function"_a, "rows"_a, "nv"_a,
          "The kind `function` (a clik_pin._core.TaskFunction) masked to `rows` of its error (empty: all).")
      .def_static(
          "user",
          [](const nb::object& task, long value_size, long dim, bool own_group, bool derivatives, int nv) {
            HeldObjects keep;
            std::shared_ptr<ExternalTask> external = held<ExternalTask>(task, "clik_pin.tasks.Task", keep);
            external->on_own_group = own_group;
            external->gives_derivatives = derivatives;
            return BoundTask{Task(external_task_function(std::move(external), value_size, dim), {}, nv),
                             std::move(keep)};
          },
          "task"_a, "value_size"_a, "dim"_a, "own_group"_a, "derivatives"_a, "nv"_a,
          "A user's clik_pin.tasks.Task, called back: f and J, and on a group of its own (own_group) "
          "its error, integrate and error_jacobian; its jacobian_derivatives when it gives them.")
      .def_static(
          "stack",
          [](const nb::list& tasks, int nv) {
            std::vector<Task> members;
            HeldObjects keep;
            for (nb::handle member : tasks) {
              const BoundTask* bound = nullptr;
              if (!nb::try_cast<const BoundTask*>(member, bound) || bound == nullptr)
                throw InvalidArgument("a stack's tasks must be clik_pin._core.Task objects");
              members.push_back(bound->task);
              keep.insert(keep.end(), bound->held.begin(), bound->held.end());
            }
            return BoundTask{Task(std::move(members), nv), std::move(keep)};
          },
          "tasks"_a, "nv"_a, "The stack f = (f₁, …, f_m), J = (J₁; …; J_m) of `tasks`, in row order.")
      .def_prop_ro("dim", [](const BoundTask& t) { return static_cast<long>(t.task.dim()); }, "Entries of e.")
      .def_prop_ro("value_size", [](const BoundTask& t) { return static_cast<long>(t.task.value_size); })
      .def_prop_ro("nv", [](const BoundTask& t) { return t.task.nv; })
      .def_prop_ro("stack_size", [](const BoundTask& t) { return static_cast<long>(t.task.members.size()); },
                   "How many tasks it stacks (0: one kind).")
      .def_prop_ro("rows", [](const BoundTask& t) { return t.task.rows; }, "The kept rows of the kind's error.")
      .def(
          "kinematics",
          [](BoundTask& self, const CoreModel& model, const Vector& q) {
            checked_configuration(self.task, model, q);
            Data& data = self.workspace(*model.model);
            Vector x;
            Matrix jacobian;
            self.task.kinematics(*model.model, data, q, x, jacobian);
            return std::make_pair(x, jacobian);
          },
          "model"_a, "q"_a, "(x, J): f(q), (value_size,), and J(q), (dim, nv).")
      .def(
          "error",
          [](const BoundTask& self, const Vector& x_d, const Vector& x) {
            if (x_d.size() != self.task.value_size || x.size() != self.task.value_size)
              throw InvalidArgument("a task value must have shape (" + std::to_string(self.task.value_size) + ",)");
            return self.task.error(x_d, x);
          },
          "x_d"_a, "x"_a, "e = x_d ⊖ x, (dim,) (eq. 8).")
      .def(
          "integrate",
          [](const BoundTask& self, const Vector& x, const Vector& v) {
            if (x.size() != self.task.value_size || v.size() != self.task.dim())
              throw InvalidArgument("x must have shape (" + std::to_string(self.task.value_size) + ",) and v (" +
                                    std::to_string(self.task.dim()) + ",)");
            return self.task.integrate(x, v);
          },
          "x"_a, "v"_a, "x ⊕ v, (value_size,).")
      .def(
          "error_jacobian",
          [](BoundTask& self, const CoreModel& model, const Vector& q, const Vector& x_d) {
            checked_configuration(self.task, model, q);
            if (x_d.size() != self.task.value_size)
              throw InvalidArgument("x_d must have shape (" + std::to_string(self.task.value_size) + ",)");
            Data& data = self.workspace(*model.model);
            Vector x;
            Matrix jacobian;
            self.task.kinematics(*model.model, data, q, x, jacobian);  // a mask's E needs the whole J at q
            return self.task.error_jacobian(x_d, x, jacobian);
          },
          "model"_a, "q"_a, "x_d"_a, "E = ∂e/∂θ of e(θ) = x_d ⊖ f(θ) at q, (dim, nv).")
      .def(
          "error_jacobian",
          [](const BoundTask& self, const Vector& x_d, const Vector& x, const Matrix& jacobian) {
            if (x_d.size() != self.task.value_size || x.size() != self.task.value_size)
              throw InvalidArgument("a task value must have shape (" + std::to_string(self.task.value_size) + ",)");
            if (jacobian.rows() != self.task.dim() || jacobian.cols() != self.task.nv)
              throw InvalidArgument("J must have shape (" + std::to_string(self.task.dim()) + ", " +
                                    std::to_string(self.task.nv) + ")");
            return self.task.error_jacobian(x_d, x, jacobian);
          },
          "x_d"_a, "x"_a, "jacobian"_a, "E = ∂e/∂θ of e(θ) = x_d ⊖ f(θ) from x = f(θ) and J(θ), (dim, nv); a masked Lie-group task "
          "has none (InvalidArgument).")
      .def(
          "jacobian_derivatives",
          [](BoundTask& self, const CoreModel& model, const Vector& q) {
            checked_configuration(self.task, model, q);
            Data& data = self.workspace(*model.model);
            return self.task.jacobian_derivatives(*model.model, data, q);
          },
          "model"_a, "q"_a, "∂J/∂θ_i for each tangent direction i: nv arrays of (dim, nv).");

  // The law (8)-(9) of a bound task and inverse on its own, one sample at a time, with the SNS
  // saturation of a step with joint limits: what a solver's step evaluates, for the tests'
  // per-component oracle (clik_pin.reference.law.ClikLaw and clik_pin.reference.sns are the plain versions).
  nb::class_<BoundLaw>(m, "ClikLaw", nb::type_slots(law_slots),
                       "The CLIK law Δθ = J#(θ)·(Δx_d + α(x_d ⊖ f(θ))), eqs. (8)-(9), one sample at a time.")
      .def(
          "__init__",
          [](BoundLaw* self, const CoreModel& model, const BoundTask& task, const BoundInverse& inverse, double alpha) {
            HeldObjects keep(task.held);
            keep.insert(keep.end(), inverse.held.begin(), inverse.held.end());
            new (self) BoundLaw{LawAtSample(model, std::make_shared<const Task>(task.task),
                                            std::make_shared<const Inverse>(inverse.inverse), alpha),
                                std::move(keep)};
          },
          "model"_a, "task"_a, "inverse"_a, "alpha"_a,
          "The law of `task` (a clik_pin._core.Task) with J# `inverse` (a clik_pin._core.Inverse) at the "
          "gain α [1/s] on `model` (a clik_pin._core.Model).")
      .def(
          "velocity",
          [](BoundLaw& self, const Vector& q, const Vector& x_d, const Vector& dx_d, const Vector& lower,
             const Vector& upper) { return self.law.velocity(q, x_d, dx_d, lower, upper); },
          "q"_a, "x_d"_a, "dx_d"_a, "lower"_a = Vector(), "upper"_a = Vector(),
          "Δθ(q), (nv,), eq. (9), at the sample x_d (value_size,), Δx_d (dim,); saturated (SNS) into the "
          "velocity box [lower, upper] when one is given.")
      .def(
          "velocity_jacobian",
          [](BoundLaw& self, const Vector& q, const Vector& x_d, const Vector& dx_d, bool exact, const Vector& lower,
             const Vector& upper) { return self.law.velocity_jacobian(q, x_d, dx_d, exact, lower, upper); },
          "q"_a, "x_d"_a, "dx_d"_a, "exact"_a, "lower"_a = Vector(), "upper"_a = Vector(),
          "∂Δθ/∂θ there, (nv, nv): eq. (26) (exact) or −αJ#J (not); the saturated law's when a box is given.")
      .def_prop_ro("evaluations", [](const BoundLaw& self) { return self.law.evaluations(); },
                   "Kinematics passes so far.");
  m.def(
      "saturate",
      [](const Matrix& jacobian, const Vector& task_vector, const Vector& lower, const Vector& upper,
         const BoundInverse& inverse) { return sns_saturation(jacobian, task_vector, lower, upper, inverse.inverse); },
      "jacobian"_a, "task_vector"_a, "lower"_a, "upper"_a, "inverse"_a,
      "The SNS saturation of J·Δθ = s·t in the velocity box [lower, upper] with J# `inverse` (a "
      "clik_pin._core.Inverse; Flacco et al. 2015, Alg. 1): (Δθ (nv,), held (nv,) uint8, s, critical).");

  // The joint limits a solver keeps (config.hpp): clamped after each ⊕, or saturated (SNS) inside
  // every step; clik_pin.backend builds them from clik_pin.limits.JointClamp and
  // clik_pin.saturation.VelocityBounds. A solver checks their sizes against its model once.
  nb::class_<ClampLimits>(m, "ClampLimits", "Joint limits clamped after each ⊕, with a velocity limit per step.")
      .def(nb::init<Vector, Vector, Vector>(), "lower"_a, "upper"_a, "max_step"_a,
           "θ_min, θ_max (nq,), ∓inf where unbounded; the velocity limits · T_s (nv,), or empty for none.")
      .def_ro("lower", &ClampLimits::lower)
      .def_ro("upper", &ClampLimits::upper)
      .def_ro("max_step", &ClampLimits::max_step);
  nb::class_<SaturationLimits>(m, "SaturationLimits", "Joint limits kept as constraints of the step (SNS).")
      .def(nb::init<std::vector<long>, std::vector<long>, Vector, Vector, Vector>(), "q_index"_a, "v_index"_a,
           "lower"_a, "upper"_a, "max_speed"_a,
           "The configuration and tangent index of each bounded coordinate, its θ_min and θ_max (b,), and "
           "|θ̇| limits (nv,), inf where none.")
      .def_ro("q_index", &SaturationLimits::q_index)
      .def_ro("v_index", &SaturationLimits::v_index)
      .def_ro("lower", &SaturationLimits::lower)
      .def_ro("upper", &SaturationLimits::upper)
      .def_ro("max_speed", &SaturationLimits::max_speed);

  // The method's row of the weight table (11), the iteration rule of eq. (52) and the implicit
  // solvers (implicit_solvers.hpp); clik_pin.backend builds them from clik_pin.integrators'
  // configurations of the same names.
  nb::class_<Method>(m, "Method", "One row of the weight table (11): ϑ and whether Δθ[k+1] is solved for.")
      .def(nb::init<double, bool>(), "weight"_a, "implicit"_a)
      .def_ro("weight", &Method::weight, "ϑ ∈ [0, 1].")
      .def_ro("implicit", &Method::implicit, "Whether Δθ[k+1] is solved for (Algorithm 1).");
  nb::class_<IterationRule>(m, "IterationRule", "How many iterations an implicit step does.")
      .def_static("from_paper", []() { return IterationRule(); }, "M = ⌊5(1+α)⌋, eq. (52).")
      .def_static(
          "fixed",
          [](int count) {
            if (count < 1) throw InvalidArgument("an iteration count must be at least 1");
            return IterationRule{false, count, NaN};
          },
          "count"_a, "Exactly `count` iterations.")
      .def_static(
          "tolerance",
          [](double tol, int cap) {
            if (!(tol > 0.0) || !std::isfinite(tol) || cap < 1)
              throw InvalidArgument("an iteration tolerance must be finite and > 0, its cap at least 1");
            return IterationRule{false, 0, tol, cap};
          },
          "tol"_a, "cap"_a, "Until the alteration is at most `tol` [rad], at most `cap` times (step 4).")
      .def_ro("paper", &IterationRule::paper)
      .def_ro("count", &IterationRule::count, "The fixed count, 0 for none.")
      .def_ro("tol", &IterationRule::tol, "The tolerance [rad], NaN for none.")
      .def_ro("cap", &IterationRule::cap)
      .def(
          "budget",
          [](const IterationRule& rule, double alpha) {
            const auto [iterations, tol] = rule.budget(alpha);
            return std::make_pair(iterations, std::isnan(tol) ? std::optional<double>() : std::optional<double>(tol));
          },
          "alpha"_a, "(max_iterations, tol or None) of Algorithm 1 at gain α [1/s].")
      .def("newton_budget", &IterationRule::newton_budget, "(cap, tol [rad]) of a Newton-type solve.");
  nb::class_<ImplicitSolver>(m, "ImplicitSolver", "A solver of the implicit equation of a step, eqs. (10)-(11).");
  nb::class_<FixedPoint, ImplicitSolver>(m, "FixedPoint", "Algorithm 1: the fixed-point iteration of eqs. (14)-(15).")
      .def(nb::init<IterationRule>(), "rule"_a)
      .def_ro("rule", &FixedPoint::rule);
  const auto guess_current = [](const std::string& guess) {
    if (guess != "current" && guess != "predictor")
      throw InvalidArgument("unknown Newton guess '" + guess + "'; use 'current' or 'predictor'");
    return guess == "current";
  };
  nb::class_<Newton, ImplicitSolver>(m, "Newton", "Damped Newton iteration with the derivative of eq. (26).")
      .def(
          "__init__",
          [guess_current](Newton* self, const IterationRule& rule, const std::string& guess, const std::string& residual) {
            if (residual != "joint" && residual != "task")
              throw InvalidArgument("unknown residual space '" + residual + "'; use 'joint' or 'task'");
            new (self) Newton(rule, guess_current(guess), residual == "task");
          },
          "rule"_a, "guess"_a = "current", "residual"_a = "joint")
      .def_ro("exact", &Newton::exact)
      .def_ro("cap", &Newton::cap)
      .def_ro("tol", &Newton::tol, "[rad] on ‖δ‖∞.")
      .def_prop_ro("guess", [](const Newton& n) { return std::string(n.guess_current ? "current" : "predictor"); })
      .def_prop_ro("residual", [](const Newton& n) { return std::string(n.task_residual ? "task" : "joint"); });
  nb::class_<QuasiNewton, Newton>(m, "QuasiNewton", "Eq. (26) without its Hessian term: ∂Δθ/∂θ ≈ −αJ#J.")
      .def(
          "__init__",
          [guess_current](QuasiNewton* self, const IterationRule& rule, const std::string& guess) {
            new (self) QuasiNewton(rule, guess_current(guess));
          },
          "rule"_a, "guess"_a = "current");

  // The built-in task kinds (tasks.hpp); clik_pin.tasks' classes build one with core_function(). A
  // kind's numbers are those of a clik_pin._core.Task of it (below), which has the component
  // methods (tests/test_core_components.py holds them to clik_pin.reference.tasks and to finite differences).
  nb::class_<TaskFunction>(m, "TaskFunction", "A built-in task kind: x = f(θ), J(θ), e = x_d ⊖ x (eq. 8), x ⊕ v.")
      .def_prop_ro("kind", [](const TaskFunction& task) { return std::string(task.kind()); },
                   "The kind's name, as clik_pin's task class gives it (core_kind).")
      .def_prop_ro("dim", [](const TaskFunction& task) { return static_cast<long>(task.dim()); },
                   "Entries of e and rows of J.")
      .def_prop_ro("value_size", [](const TaskFunction& task) { return static_cast<long>(task.value_size()); },
                   "Entries of a task value x.")
      .def_prop_ro("quaternion_at", [](const TaskFunction& task) { return static_cast<long>(task.quaternion_at()); },
                   "The first entry of the unit quaternion x holds, or -1 (quaternions_at).");
  nb::class_<PositionTask, TaskFunction>(m, "PositionTask", "The frame's world position [m], LOCAL_WORLD_ALIGNED.")
      .def(nb::init<pinocchio::FrameIndex>(), "frame_id"_a);
  nb::class_<OrientationTask, TaskFunction>(m, "OrientationTask", "The frame's orientation (qx, qy, qz, qw), LOCAL.")
      .def(nb::init<pinocchio::FrameIndex>(), "frame_id"_a);
  nb::class_<PoseTask, TaskFunction>(m, "PoseTask", "The frame's placement (x, y, z, qx, qy, qz, qw), LOCAL.")
      .def(nb::init<pinocchio::FrameIndex>(), "frame_id"_a);
  nb::class_<PlanarPositionTask, TaskFunction>(m, "PlanarPositionTask", "The frame's (x, y) in the world plane [m].")
      .def(nb::init<pinocchio::FrameIndex>(), "frame_id"_a);
  nb::class_<PlanarPoseTask, TaskFunction>(m, "PlanarPoseTask", "The frame's (x, y, yaw), yaw in [−π, π).")
      .def(nb::init<pinocchio::FrameIndex>(), "frame_id"_a);
  nb::class_<CenterOfMassTask, TaskFunction>(m, "CenterOfMassTask", "The centre of mass, world [m].").def(nb::init<>());
  nb::class_<RelativePositionTask, TaskFunction>(m, "RelativePositionTask", "Frame A's position in frame B [m].")
      .def(nb::init<pinocchio::FrameIndex, pinocchio::FrameIndex>(), "frame_id"_a, "reference_id"_a);
  nb::class_<RelativePoseTask, TaskFunction>(m, "RelativePoseTask", "Frame A's pose in frame B, LOCAL.")
      .def(nb::init<pinocchio::FrameIndex, pinocchio::FrameIndex>(), "frame_id"_a, "reference_id"_a);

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

  // What a control cycle did, kept beside the caller's pin.Data (the Model/Data split): each
  // Solver.step writes into the one it is given, nothing stays in the solver for the caller.
  nb::class_<CycleData>(m, "StepData", "What the last Solver.step(..., cycle) did.")
      .def(nb::init<>())
      .def_prop_ro("iterations", [](const CycleData& c) { return c.record.iterations; })
      .def_prop_ro("alteration", [](const CycleData& c) { return c.record.alteration; })
      .def_prop_ro("ratio", [](const CycleData& c) { return c.record.ratio; })
      .def_prop_ro("converged", [](const CycleData& c) { return c.record.converged; })
      .def_prop_ro("evaluations", [](const CycleData& c) { return c.record.evaluations; })
      .def_prop_ro("residual", [](const CycleData& c) { return c.record.residual; })
      .def_prop_ro("held", [](const CycleData& c) { return ByteVector(c.held); },
                   "Joints held at a limit (clipped, with the clamp), uint8 (nv,).")
      .def_prop_ro("scale", [](const CycleData& c) { return c.scale; }, "The task (or the clamp's velocity) scale.");

  nb::class_<Solver>(m, "SolverBase", "The compiled solver's methods (built as a Solver).")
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
      .def("step", &step, "q"_a, "x_d"_a, "dx_d"_a, "x_d_next"_a.none(), "dx_d_next"_a.none(), "out"_a, "cycle"_a,
           "One control cycle: θ[k+1] into out (nq,), what the step did into cycle (a StepData).")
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
      .def_prop_ro("evaluations", &Solver::evaluations);
  nb::class_<HeldSolver, Solver>(m, "Solver", nb::type_slots(solver_slots), nb::is_weak_referenceable())
      .def(
          "__init__",
          [](HeldSolver* self, const CoreModel& model, const BoundTask& task, const BoundInverse& inverse,
             double alpha, const Method& method, double dt, const nb::object& solver, const nb::object& limits,
             double rotation_tolerance) {
            HeldObjects keep;
            const SolverConfig config =
                solver_config(task, inverse, alpha, method, dt, solver, limits, rotation_tolerance, keep);
            new (self) HeldSolver(model, config, std::move(keep));
          },
          "model"_a, nb::kw_only(), "task"_a, "inverse"_a, "alpha"_a, "method"_a, "dt"_a, "solver"_a = nb::none(),
          "limits"_a = nb::none(), "rotation_tolerance"_a = SolverConfig().rotation_tolerance,
          "A solver of `model` (a clik_pin._core.Model) for the bound objects of one CLIK solver: the task, "
          "J# (eq. 9), the gain α [1/s], the method's row of the weight table (11), T_s [s], the implicit "
          "solver (None: Algorithm 1 under eq. 52), the joint limits (None: none) and the tolerance on RᵀR = I "
          "of a target given as a matrix (clik_pin.backend.core_config gives them all).");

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

  m.def("recorded_singular_measure", &recorded_singular_measure, "jacobian"_a,
        "σ_min/σ_max of J as a run records it for its verdict: the value below EXACT_MEASURE_BELOW, "
        "a certified lower bound of it at or above.");
  m.attr("EXACT_MEASURE_BELOW") = EXACT_MEASURE_BELOW;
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
