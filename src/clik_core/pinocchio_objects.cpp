// Pinocchio's own Python objects read in place: a pin.Model handed to the core is the C++
// pinocchio::Model that pin's bindings wrap, found through boost.python's converter registry
// (the pin wheel's libboost_python, which both modules share). No copy, no serialization: the
// core reads the caller's model as it is at each step, as Pinocchio's own functions do.
#include "clik_core/solver.hpp"

#include <boost/python/converter/from_python.hpp>
#include <boost/python/converter/registered.hpp>
#include <pinocchio/multibody.hpp>

namespace clik {

const Model* model_in_python_object(void* python_object) {
  namespace converter = boost::python::converter;
  void* found = converter::get_lvalue_from_python(static_cast<PyObject*>(python_object),
                                                  converter::registered<Model>::converters);
  return static_cast<const Model*>(found);
}

}  // namespace clik
