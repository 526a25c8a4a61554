"""The layout of issues 11 and 19: the core imports no study, no paper and no matplotlib; imports stay light;
no import circles; the paper's equations are computed by the compiled core and written out only in the reference."""

from __future__ import annotations

import ast
import importlib
import json
import pkgutil
import re
import subprocess
import sys
import types
from pathlib import Path

import clik_pin

CORE_PACKAGE = Path(clik_pin.__file__).parent
#: Packages outside the core: the core must not import them.
NOT_CORE = ("clik_pin.paper", "clik_pin.study", "clik_pin.tools", "matplotlib")


def _modules_after(code: str) -> list[str]:
    """The modules loaded by running ``code`` in a fresh interpreter."""
    script = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    output = subprocess.run([sys.executable, "-c", script], check=True, capture_output=True, text=True).stdout
    return json.loads(output.splitlines()[-1])


def _core_modules() -> list[str]:
    names = []
    for module in pkgutil.walk_packages([str(CORE_PACKAGE)], prefix="clik_pin."):
        if not module.name.startswith(NOT_CORE) and not module.name.startswith("clik_pin.cli.") \
                and module.name != "clik_pin.__main__":
            names.append(module.name)
    return names


def test_core_modules_import_no_study_paper_or_matplotlib() -> None:
    core = _core_modules()
    assert "clik_pin.reference.law" in core and "clik_pin.integrators.fixed_point" in core
    loaded = _modules_after("\n".join(f"import {name}" for name in core) + "\nimport clik_pin\nclik_pin.run")
    assert [name for name in loaded if name.startswith(NOT_CORE)] == []


def test_import_and_version_load_neither_numpy_nor_pinocchio() -> None:
    for code in ("import clik_pin", "from clik_pin.cli import build_parser\nbuild_parser(['--version'])"):
        loaded = _modules_after(code)
        assert not [name for name in loaded if name.split(".")[0] in ("numpy", "pinocchio", "matplotlib")], code


def test_each_subcommand_imports_only_itself() -> None:
    loaded = _modules_after("from clik_pin.cli import build_parser\nbuild_parser(['robots'])")
    assert "clik_pin.cli.robots" in loaded
    assert not {"clik_pin.cli.paper", "clik_pin.cli.sweep", "clik_pin.paper.reproduce"} & set(loaded)


def _type_checking_names() -> dict[str, tuple[str, str]]:
    """The names clik_pin/__init__.py's TYPE_CHECKING block binds: name → (module, the module's name for it)."""
    import ast

    tree = ast.parse((CORE_PACKAGE / "__init__.py").read_text())
    (block,) = [node for node in tree.body
                if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING"]
    names: dict[str, tuple[str, str]] = {}
    for node in block.body:
        if isinstance(node, ast.ImportFrom):
            for alias in node.names:
                assert alias.asname is not None, f"{alias.name}: import it 'as {alias.name}' (an explicit re-export)"
                assert alias.asname not in names, f"{alias.asname} is imported twice"
                names[alias.asname] = (str(node.module), alias.name)
        elif isinstance(node, ast.Assign):  # an alias of a name imported above: load = load_result
            (target,) = node.targets
            names[target.id] = names[node.value.id]  # type: ignore[attr-defined]
        else:
            raise AssertionError(f"unexpected statement in the TYPE_CHECKING block: {ast.dump(node)}")
    return names


def test_the_public_names_are_one_list() -> None:
    """__all__, dir(), the lazy imports and the type checkers' imports all come from (or agree with) _PUBLIC."""
    public = {name: module for module, names in clik_pin._PUBLIC.items() for name in names}
    assert len(public) == sum(len(names) for names in clik_pin._PUBLIC.values()), "a name listed twice"
    aliases = clik_pin._ALIASES
    assert sorted(clik_pin.__all__) == sorted([*public, *aliases, "__version__"])
    assert set(clik_pin.__all__) <= set(dir(clik_pin))
    expected = {name: (module, name) for name, module in public.items()}
    expected.update({alias: (public[target], target) for alias, target in aliases.items()})
    assert _type_checking_names() == expected
    for name, (module, defined) in expected.items():  # each lazy name is the object its module defines
        assert getattr(clik_pin, name) is getattr(importlib.import_module(module), defined), name
    assert clik_pin.load is clik_pin.load_result


def test_the_public_names_are_user_facing() -> None:
    """The engine's parts and the backend stay in their modules; what README and docs use is public."""
    engine = {"ClikLaw", "simulate", "StepRecord", "Integrator", "FixedPoint", "IterationRule", "PinocchioSpace",
              "VectorSpace", "get_method", "make_solver", "BACKENDS", "backend", "choose_backend"}
    assert not engine & set(clik_pin.__all__)
    assert not [name for name in clik_pin.__all__ if name.startswith("_") and name != "__version__"]
    assert not [name for name in clik_pin.__all__ if "backend" in name.lower()]
    readme_and_docs = "\n".join(path.read_text() for path in [CORE_PACKAGE.parent / "README.md",
                                                             *(CORE_PACKAGE.parent / "docs").glob("*.md")])
    used = set(re.findall(r"\bclik_pin\.([A-Za-z]\w*)\b(?!\.)", readme_and_docs))
    submodules = {module.name for module in pkgutil.iter_modules([str(CORE_PACKAGE)])}
    assert used - submodules <= set(clik_pin.__all__)


def test_lazy_names_are_the_objects_even_after_their_modules_load() -> None:
    for module in _core_modules():  # binds every submodule on the package, which must not hide a public name
        importlib.import_module(module)
    assert callable(clik_pin.run) and clik_pin.run.__module__ == "clik_pin.simulate"
    assert clik_pin.load is clik_pin.load_result
    assert isinstance(clik_pin.simulate, types.ModuleType)  # not public: the submodule, as in any package


def _package_imports(annotations: bool = False) -> dict[str, set[str]]:
    """Each module of clik_pin → the clik_pin modules it imports at run time (also inside functions).

    With ``annotations``, also those it imports for its annotations only (``if TYPE_CHECKING:``).
    """
    import ast

    modules = {}
    for path in CORE_PACKAGE.rglob("*.py"):
        parts = path.relative_to(CORE_PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        modules[name] = path
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(path.read_text())
        type_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                     and getattr(block.test, "id", None) == "TYPE_CHECKING" for n in ast.walk(block)}
        for node in ast.walk(tree):
            if id(node) in type_only and not annotations:  # imports for annotations only: none at run time
                continue
            if isinstance(node, ast.ImportFrom):
                base = package
                for _ in range(max(node.level - 1, 0)):
                    base = base.rpartition(".")[0]
                target = (base + ("." + node.module if node.module else "")) if node.level else (node.module or "")
                candidates = [target] + [f"{target}.{alias.name}" for alias in node.names]
            elif isinstance(node, ast.Import):
                candidates = [alias.name for alias in node.names]
            else:
                continue
            graph[name] |= {c for c in candidates if c in modules and c != name and name != "clik_pin"}
    return graph


def test_no_import_circles_in_the_package() -> None:
    """No module imports, directly or through others, a module that imports it.

    Function-level imports count, and so do imports for annotations only: a module that names
    another's type in its signatures depends on it as much (the replay page takes a protocol of
    what it reads of a recorded scene, not the recorder that writes pages with it).
    """
    graph = _package_imports(annotations=True)
    assert "clik_pin.stops" in graph["clik_pin.backend"]  # the graph sees imports
    assert "clik_pin.robot" in graph["clik_pin.cli.common"]  # and those under TYPE_CHECKING only
    circles = []
    for start in graph:
        stack, seen = [(start, [start])], set()
        while stack:
            node, trail = stack.pop()
            for following in graph[node]:
                if following == start:
                    circles.append(" -> ".join([*trail, start]))
                elif following not in seen:
                    seen.add(following)
                    stack.append((following, [*trail, following]))
    assert circles == []


#: Calls that compute the paper's equations (f, J, e of eq. 8, J# of eq. 9, eq. 26's ∂J/∂θ_i): the
#: core computes them, and the plain reference (clik_pin.reference) writes them out for the tests.
#: Norms, a result's singular values and Pinocchio's ⊕/⊖ stay where results are judged and shown.
EQUATION_CALLS = {
    "np.linalg.solve", "np.linalg.pinv", "np.linalg.lstsq", "np.linalg.qr", "np.linalg.inv",
    "pin.computeFrameJacobian", "pin.getFrameJacobian", "pin.computeJointJacobians", "pin.jacobianCenterOfMass",
    "pin.computeJointKinematicHessians", "pin.getFrameKinematicHessian", "pin.getJointKinematicHessian",
    "pin.log6", "pin.log3", "pin.exp6", "pin.exp3", "pin.Jlog6", "pin.Jlog3", "pin.dDifference",
}


def _calls_in(path: Path) -> set[str]:
    """The dotted names ``a.b.c`` called in a module."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            parts, target = [], node.func
            while isinstance(target, ast.Attribute):
                parts.append(target.attr)
                target = target.value
            if isinstance(target, ast.Name):
                found.add(".".join([target.id, *reversed(parts)]))
    return found


def test_no_module_outside_the_core_and_the_reference_computes_the_papers_equations() -> None:
    """Issue 19: the numerics are the compiled core's; their plain version is clik_pin.reference only."""
    reference = CORE_PACKAGE / "reference"
    assert _calls_in(reference / "tasks.py") & EQUATION_CALLS  # the check sees such calls
    computing = {
        str(path.relative_to(CORE_PACKAGE.parent)): sorted(_calls_in(path) & EQUATION_CALLS)
        for path in CORE_PACKAGE.rglob("*.py") if reference not in path.parents
    }
    assert {path: calls for path, calls in computing.items() if calls} == {}


def test_nothing_at_run_time_imports_the_reference() -> None:
    """No module outside clik_pin.reference imports it (also inside functions), and a run, a
    controller's step load none of it."""
    importers = sorted(name for name, imported in _package_imports().items()
                       if not name.startswith("clik_pin.reference")
                       and any(i == "clik_pin.reference" or i.startswith("clik_pin.reference.") for i in imported))
    assert importers == []
    loaded = _modules_after(
        "import numpy as np, clik_pin\n"
        "arm = clik_pin.load_robot('elbow3r')\n"
        "q0 = np.array([0.0, 0.3, 1.2])\n"
        "for method, solver in (('ee', 'fixed-point'), ('it', 'newton'), ('ie', 'quasi-newton')):\n"
        "    clik_pin.run(arm, 'ee', np.array([0.2, 0.1, 0.3]), q0, task='position', method=method, solver=solver,\n"
        "                 warn=False)\n"
        "controller = clik_pin.ClikController(arm, 'ee', task='position')\n"
        "controller.step(q0, np.array([0.2, 0.1, 0.3]), np.zeros(3))\n"
    )
    assert [name for name in loaded if name.startswith("clik_pin.reference")] == []
