"""What a Python task, inverse or null-space objective is to the compiled core: a bound class.

``clik_pin._core`` binds the core's interfaces of a task, a generalized inverse and a null-space
objective as ``TaskBase``, ``InverseBase`` and ``ObjectiveBase`` (nanobind trampolines,
``src/clik_core/bindings.cpp``). :class:`clik_pin.tasks.Task`,
:class:`clik_pin.inverse.GeneralizedInverse` and :class:`clik_pin.inverse.NullSpaceObjective`
derive from them through :class:`CoreBound`, so every Python subclass *is* an object of the core:
a solver built on one calls its methods back, under the core's own law, integrators, solvers
and limits (docs/core.md, "Your own task or inverse").
"""

from __future__ import annotations

import importlib
from typing import Any, ClassVar

#: The compiled module (typed loosely: it has no stubs) and the bound bases it defines.
_core: Any = importlib.import_module("clik_pin._core")
TaskBase: Any = _core.TaskBase
InverseBase: Any = _core.InverseBase
ObjectiveBase: Any = _core.ObjectiveBase


class CoreBound:
    """Mixin of the Python bases of a bound class: the C++ part is built with the object, and pickles.

    The C++ base is constructed in ``__new__``, before any ``__init__``, so that a subclass works
    whether or not its ``__init__`` calls its parent's. Pickling and copying keep the Python
    attributes (``__getstate__``, but not those named ``_cached_…``: the core's objects a task keeps) and
    build a new C++ part (with no workspace yet).
    ``@abstractmethod`` is kept as :class:`abc.ABC` would (a nanobind type cannot also be an
    ``ABCMeta``): a class that leaves one unimplemented cannot be instantiated.
    """

    #: The bound class of ``clik_pin._core`` whose ``__init__`` builds the C++ part.
    _core_base: ClassVar[type]
    _abstract: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._abstract = tuple(
            sorted(name for name in dir(cls) if getattr(getattr(cls, name, None), "__isabstractmethod__", False))
        )

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        """A new object with its C++ part built, or TypeError for a class with abstract methods left."""
        if cls._abstract:
            names = ", ".join(repr(name) for name in cls._abstract)
            raise TypeError(f"Can't instantiate abstract class {cls.__name__} without an implementation for {names}")
        self = super().__new__(cls)
        cls._core_base.__init__(self)  # type: ignore[misc]
        return self

    def __getstate__(self) -> dict[str, Any]:
        return {name: value for name, value in vars(self).items() if not name.startswith("_cached_")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        vars(self).update(state)
