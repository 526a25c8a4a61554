// CoreModel (solver.hpp): the model handed over as pin.Model.saveToString(). Boost's
// serialization is the heaviest include of the core, so it has this unit to itself.
#include "clik_core/errors.hpp"
#include "clik_core/solver.hpp"

#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

namespace clik {

CoreModel::CoreModel(const std::string& serialized) {
  auto loaded = std::make_shared<Model>();
  try {
    loaded->loadFromString(serialized);
  } catch (const std::exception& error) {
    throw InvalidArgument(std::string("the compiled core cannot read this model (pin.Model.saveToString): ") +
                          error.what());
  }
  model = loaded;
}

int CoreModel::nq() const { return model->nq; }
int CoreModel::nv() const { return model->nv; }
int CoreModel::nframes() const { return static_cast<int>(model->nframes); }

}  // namespace clik
