"""The compiled core ``clik_pin._core``, loaded once and checked against the installed pin.

Every module that talks to the core takes it, and the core's object of a ``pin.Model``
(:func:`core_model`), from here (:mod:`clik_pin.backend` for runs and
control cycles, :mod:`clik_pin.core_task` for a task's bound object), so that a core that is not
built, or was built against another pin, is named with the fix at the first import.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from collections import OrderedDict
from typing import Any

import pinocchio as pin

from clik_pin import _BUILD_HINT


def _load_core() -> Any:
    """The compiled module ``clik_pin._core``.

    Raises:
        ImportError: If it is not built, does not load, or was built against another pin than
            the one installed (its libpinocchio ABI would not match); the message says how to fix it.
    """
    try:
        _core_build = importlib.import_module("clik_pin._core_build")
    except ImportError:
        raise ImportError(f"clik_pin's compiled core is not built: {_BUILD_HINT}") from None
    installed = importlib.metadata.version("pin")
    if installed != _core_build.PIN_VERSION:
        raise ImportError(
            f"clik_pin's compiled core was built against pin {_core_build.PIN_VERSION} but pin {installed} is "
            f"installed (libpinocchio's ABI differs between versions): reinstall clik-pin (pip install -e .) "
            f"or install pin=={_core_build.PIN_VERSION}"
        )
    try:
        return importlib.import_module("clik_pin._core")
    except ImportError as error:
        raise ImportError(f"clik_pin's compiled core does not load ({error}): {_BUILD_HINT}") from None


#: The compiled module ``clik_pin._core``.
core: Any = _load_core()

#: The core's refusal of an input it cannot read in place (the Python checks then name the problem).
BadInput: type[Exception] = core.BadInput
#: The core's notice that a borrowed model's limits or structure changed since a solver was built.
ModelChanged: type[Exception] = core.ModelChanged


#: The core's models by ``id`` of the ``pin.Model``, each with a copy to detect later changes.
_models: OrderedDict[int, tuple[pin.Model, Any]] = OrderedDict()
_MODEL_CACHE = 8


def core_model(model: pin.Model) -> Any:
    """The core's model of ``model``: the ``pin.Model`` itself, or a copy where it cannot be read in place.

    The core reads the C++ model inside the ``pin.Model`` object (``_core.Model.borrow``), so its
    solvers see the model as it is at each step, as Pinocchio's functions do (``.borrowed`` is
    true). Where that is not possible (a pin whose bindings the core cannot read), the model is
    handed over as ``model.saveToString()``, cached: a model seen before and equal to it
    (``pin.Model.__eq__``) reuses its copy, so a changed model, or a new one at a reused address,
    is handed over again.
    """
    borrowed = core.Model.borrow(model)
    if borrowed is not None:
        return borrowed
    cached = _models.get(id(model))
    if cached is not None and cached[0] == model:
        _models.move_to_end(id(model))
        return cached[1]
    handed_over = core.Model(model.saveToString())
    _models[id(model)] = (pin.Model(model), handed_over)
    while len(_models) > _MODEL_CACHE:
        _models.popitem(last=False)
    return handed_over
