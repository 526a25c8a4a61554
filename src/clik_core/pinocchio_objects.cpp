// Pinocchio's own Python objects read in place: a pin.Model handed to the core is the C++
// pinocchio::Model that pin's bindings wrap, found through boost.python's converter registry
// (the pin wheel's libboost_python, which both modules share). No copy, no serialization: the
// core reads the caller's model as it is at each step, as Pinocchio's own functions do. A
// control cycle's pin.SE3, pin.Quaternion (eigenpy's) and pin.Motion are read the same way.
#include "clik_core/solver.hpp"

#include <boost/python/converter/from_python.hpp>
#include <boost/python/converter/registered.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

namespace clik {

const Model* model_in_python_object(void* python_object) {
  namespace converter = boost::python::converter;
  void* found = converter::get_lvalue_from_python(static_cast<PyObject*>(python_object),
                                                  converter::registered<Model>::converters);
  return static_cast<const Model*>(found);
}

namespace {

// The C++ object of type T that a Python object wraps, or null.
template <typename T>
const T* wrapped(void* python_object) {
  namespace converter = boost::python::converter;
  return static_cast<const T*>(
      converter::get_lvalue_from_python(static_cast<PyObject*>(python_object), converter::registered<T>::converters));
}

}  // namespace

bool se3_in_python_object(void* python_object, Eigen::Matrix4d& homogeneous) {
  const auto* placement = wrapped<pinocchio::SE3>(python_object);
  if (placement == nullptr) return false;
  homogeneous = placement->toHomogeneousMatrix();
  return true;
}

bool quaternion_in_python_object(void* python_object, Eigen::Matrix3d& rotation) {
  const auto* quaternion = wrapped<Eigen::Quaterniond>(python_object);
  if (quaternion == nullptr) return false;
  rotation = quaternion->toRotationMatrix();
  return true;
}

bool motion_in_python_object(void* python_object, Eigen::Matrix<double, 6, 1>& vector) {
  const auto* motion = wrapped<pinocchio::Motion>(python_object);
  if (motion == nullptr) return false;
  vector = motion->toVector();
  return true;
}

}  // namespace clik
