"""The compiled core ``clik_pin._core``, loaded once and checked against the installed pin.

Every module that talks to the core takes it from here (:mod:`clik_pin.backend` for runs and
control cycles, :mod:`clik_pin.core_task` for a task's bound object), so that a core that is not
built, or was built against another pin, is named with the fix at the first import.
"""

from __future__ import annotations

import importlib
import importlib.metadata
from typing import Any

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
