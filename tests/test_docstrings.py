"""Every public function's arguments are documented: python-control's habit, checked with
numpydoc's docscrape.

Each public function and method with arguments has a numpydoc ``Parameters`` section naming
every argument (``self`` and ``cls`` aside), and nothing it does not take. A class documents
its constructor's arguments in its own docstring. The modules listed in ``CHECKED`` are held
to it; a module joins the list when its docstrings are complete, and none leaves it.
"""

from __future__ import annotations

import importlib
import inspect

import pytest
from numpydoc.docscrape import ClassDoc, FunctionDoc

#: The modules whose every public function and method documents its arguments.
CHECKED = (
    "blade_rig_sim.analysis.classify",
    "blade_rig_sim.analysis.defaults",
    "blade_rig_sim.analysis.streams",
    "blade_rig_sim.analysis.summary",
    "blade_rig_sim.bags.repair",
    "blade_rig_sim.bags.seal",
    "blade_rig_sim.control.linear",
    "blade_rig_sim.errors",
    "blade_rig_sim.faces",
    "blade_rig_sim.live.http",
    "blade_rig_sim.model.airfoil",
    "blade_rig_sim.model.arithmetic",
    "blade_rig_sim.model.elementary",
    "blade_rig_sim.model.kernel_source",
    "blade_rig_sim.model.onera_sets",
    "blade_rig_sim.model.parameter_table",
    "blade_rig_sim.model.presets",
    "blade_rig_sim.model.warmup",
    "blade_rig_sim.network",
    "blade_rig_sim.report.axes",
    "blade_rig_sim.report.cluster",
    "blade_rig_sim.report.limiting",
    "blade_rig_sim.report.lines",
    "blade_rig_sim.report.paper",
    "blade_rig_sim.report.refine",
    "blade_rig_sim.resources",
    "blade_rig_sim.rig.arguments",
    "blade_rig_sim.rig.broadcast",
    "blade_rig_sim.rig.changes",
    "blade_rig_sim.rig.findings",
    "blade_rig_sim.rig.intake",
    "blade_rig_sim.rig.loop",
    "blade_rig_sim.rig.outputs",
    "blade_rig_sim.rig.turns",
    "blade_rig_sim.ros.interfaces",
    "blade_rig_sim.stepping.simulate",
    "blade_rig_sim.testing.bench",
    "blade_rig_sim.testing.domains",
    "blade_rig_sim.tools.baginfo",
    "blade_rig_sim.tools.bringup",
    "blade_rig_sim.tools.cli",
    "blade_rig_sim.tools.supervisor",
)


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


@pytest.mark.parametrize("module_name", CHECKED)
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
