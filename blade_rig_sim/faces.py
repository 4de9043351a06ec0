"""A layer's public face: every public name its modules define, importable from the layer.

``from blade_rig_sim.rig import RigSession`` works as ``from blade_rig_sim.rig.session import
RigSession`` does, as rosbags' ``rosbag2`` package re-exports its modules' names. The face is
lazy (PEP 562): a layer's name is imported from its module when it is first used, so importing
one module of a layer does not import the others (the analysis' matplotlib, the report's
sweeps, rclpy). The names are read from the modules' own ``__all__`` without importing them;
a name that two modules of a layer define (``main``, ``FloatArray``), or that is also the name
of one of its modules (``report.bifurcation``), stays with its modules.
"""

from __future__ import annotations

import ast
import functools
import importlib
import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["face", "public_names", "with_parameters"]


def public_names(path: Path) -> list[str]:
    """The names a module's ``__all__`` lists that the module itself defines (not re-exports).

    Parameters
    ----------
    path : Path
        The module's source file.
    """
    tree = ast.parse(path.read_text())
    listed: list[str] = []
    defined: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            defined.add(node.name)
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign):
            targets, value = [node.target], node.value or ast.Constant(None)
        else:
            continue
        for target in targets:
            names = target.elts if isinstance(target, ast.Tuple) else [target]
            defined |= {n.id for n in names if isinstance(n, ast.Name)}
            if isinstance(target, ast.Name) and target.id == "__all__" and isinstance(
                    value, (ast.List, ast.Tuple)):
                listed = [str(e.value) for e in value.elts if isinstance(e, ast.Constant)]
    return [n for n in listed if n in defined]


def face(package: str, init_file: str) -> tuple[Callable[[], list[str]],
                                                 Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__all__``, ``__getattr__`` and ``__dir__`` of a layer's ``__init__``.

    Parameters
    ----------
    package : str
        The layer's name (its ``__name__``).
    init_file : str
        Its ``__init__.py`` (its ``__file__``): the modules beside it are the layer's.
    """
    @functools.cache
    def homes() -> dict[str, str]:
        modules = sorted(p for p in Path(init_file).parent.glob("*.py")
                         if p.stem not in ("__init__", "__main__"))
        found: dict[str, list[str]] = {}
        for path in modules:
            for name in public_names(path):
                found.setdefault(name, []).append(path.stem)
        stems = {p.stem for p in modules}
        return {name: mods[0] for name, mods in found.items()
                if len(mods) == 1 and name not in stems}

    def names() -> list[str]:
        return sorted(homes())

    def getattr_(name: str) -> Any:
        if name == "__all__":
            return names()
        module = homes().get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def dir_() -> list[str]:
        return names()

    return names, getattr_, dir_


def with_parameters(parameters: str) -> Callable[[Any], Any]:
    """A decorator appending a family's shared numpydoc ``Parameters`` text to a docstring.

    For functions that all take the same arguments (the gust models, the sensor errors): the
    section is written once, and numpydoc and Sphinx read it from ``__doc__`` as if written
    in each.

    Parameters
    ----------
    parameters : str
        The section, ``Parameters`` heading included.
    """
    def decorate(func: Any) -> Any:
        func.__doc__ = inspect.cleandoc(func.__doc__ or "") + "\n" + parameters
        return func

    return decorate

