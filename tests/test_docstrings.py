"""Every public function's arguments are documented: python-control's habit, checked with
numpydoc's docscrape.

Each public function and method with arguments has a numpydoc ``Parameters`` section naming
every argument (``self`` and ``cls`` aside), and nothing it does not take. A class documents
its constructor's arguments in its own docstring. Every module of the package is held to it.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

import blade_rig_sim

#: Every module of the package (``__main__`` aside: importing it runs the command line).
MODULES = tuple(info.name
                for info in pkgutil.walk_packages(blade_rig_sim.__path__, "blade_rig_sim.")
                if not info.name.endswith("__main__"))


def _arguments(func: object) -> list[str]:
    params = inspect.signature(func).parameters.values()  # type: ignore[arg-type]
    return [("*" if p.kind is p.VAR_POSITIONAL else "**" if p.kind is p.VAR_KEYWORD else "")
            + p.name for p in params if p.name not in ("self", "cls")]


def _documented(doc: FunctionDoc | ClassDoc) -> list[str]:
    return [name.strip() for p in doc["Parameters"] for name in p.name.split(",")]


def _callables(module: object) -> list[tuple[str, object, bool]]:
    """(name, function or class, whether it is a class) of what the module makes public."""
    out: list[tuple[str, object, bool]] = []
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if inspect.isfunction(obj) and obj.__module__ == module.__name__:  # type: ignore[attr-defined]
            out.append((name, obj, False))
        elif inspect.isclass(obj) and obj.__module__ == module.__name__:  # type: ignore[attr-defined]
            if "__init__" in vars(obj) and not getattr(obj, "__dataclass_fields__", None) \
                    and not getattr(obj, "_is_protocol", False):
                out.append((name, obj, True))
            out += [(f"{name}.{m}", f, False) for m, f in vars(obj).items()
                    if inspect.isfunction(f) and not m.startswith("_")]
            out += [(f"{name}.{m}", f.__func__, False) for m, f in vars(obj).items()
                    if isinstance(f, (classmethod, staticmethod)) and not m.startswith("_")]
    return out


@pytest.mark.parametrize("module_name", MODULES)
def test_every_argument_is_documented(module_name: str) -> None:
    module = importlib.import_module(module_name)
    wrong = []
    for name, obj, is_class in _callables(module):
        func = obj.__init__ if is_class else obj  # type: ignore[misc]
        wanted = _arguments(func)
        if not wanted:
            continue
        doc = ClassDoc(obj) if is_class else FunctionDoc(obj)
        have = _documented(doc)
        if have != wanted:
            wrong.append(f"{name}: Parameters {have}, arguments {wanted}")
    assert not wrong, "\n".join(wrong)
