"""The package's layers, read from its source: no upward import, no cycle, rclpy and matplotlib
only where they belong."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "blade_rig_sim"
#: Each layer and the layers it may import (besides itself and the package's base modules).
LAYERS: dict[str, set[str]] = {
    "model": set(),
    "stepping": {"model"},
    "bags": set(),
    "scene": {"model"},
    "rig": {"model", "stepping", "bags", "scene"},
    "analysis": {"model", "stepping", "bags"},
    "report": {"model", "stepping", "analysis"},
    "live": {"model", "stepping", "bags", "rig", "analysis", "scene"},
    "control": {"model", "stepping", "rig"},
    "fmi": {"model", "stepping", "rig"},
    "ros": {"model", "stepping", "bags", "rig", "live", "control", "fmi", "scene"},
    "tools": {"model", "stepping", "bags", "rig", "analysis", "report", "live", "ros",
              "control", "fmi", "scene"},
    "testing": {"analysis", "bags", "model", "rig", "ros", "tools"},
}
#: Below every layer; they import only each other.
BASE = {"errors", "resources", "files", "network", "protocol", "protocol_tables", "faces"}
#: Third-party packages that only some modules may import.
RESTRICTED = {"rclpy": ("ros.",),
              "matplotlib": ("analysis.plots", "analysis.scene_picture", "report.figures",
                             "report.collect"),
              "websockets": ("live.",),
              "pythonfmu": ("fmi.slave2", "fmi.export"), "pythonfmu3": ("fmi.slave3", "fmi.export")}


def modules() -> dict[str, Path]:
    return {".".join(p.relative_to(PACKAGE).with_suffix("").parts): p
            for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts}


def imports(path: Path) -> set[str]:
    """Every module a file imports, lazily inside functions or not, TYPE_CHECKING included."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return found


def layer_of(module: str) -> str:
    return module.split(".", maxsplit=1)[0]


def internal(path: Path) -> set[str]:
    """This package's modules that ``path`` imports, without the package prefix."""
    names = {m.removeprefix("blade_rig_sim.") for m in imports(path)
             if m.startswith("blade_rig_sim.")}
    known = modules()
    return {n for n in names if n in known or n in LAYERS or n in BASE}


def upward_imports(module: str, path: Path) -> set[str]:
    """The package modules that ``module`` (at ``path``) imports from above or beside its
    layer: the rule itself."""
    layer = layer_of(module)
    allowed = ({layer} | LAYERS[layer] | BASE) if layer in LAYERS else BASE
    return {m for m in internal(path) if layer_of(m) not in allowed}


@pytest.mark.parametrize("module", sorted(modules()))
def test_imports_go_down_the_layers_only(module: str) -> None:
    if module in ("__init__", "__main__"):
        return
    upward = upward_imports(module, modules()[module])
    assert not upward, f"{module} imports {sorted(upward)} from a layer above or beside it"


@pytest.mark.parametrize("module", sorted(modules()))
def test_rclpy_and_matplotlib_only_where_they_belong(module: str) -> None:
    used = {m.split(".")[0] for m in imports(modules()[module])}
    for package, owners in RESTRICTED.items():
        if package in used:
            assert module.startswith(owners), f"{module} imports {package}"


def test_no_module_import_cycle() -> None:
    graph = {m: {d for d in internal(p) if d in modules()} for m, p in modules().items()}
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in graph[m]:
            if state.get(d) == 1:
                raise AssertionError("import cycle: " + " → ".join([*path, m, d]))
            if d not in state:
                visit(d, [*path, m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])


def test_every_layer_is_a_folder_and_every_folder_a_layer() -> None:
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders == set(LAYERS)
    loose = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__", "__main__"}
    assert loose == BASE


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    """The test above can fail: a model module importing the ROS layer is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from blade_rig_sim.ros.node import RigNode\n")
    assert upward_imports("model.bad", bad) == {"ros.node"}  # the rule, not just the parser
    assert upward_imports("tools.bad", bad) == set()  # the tools may use the ROS layer


def test_every_module_names_its_public_face_in_dunder_all() -> None:
    """Each module's ``__all__`` lists what it defines for others (python-control's and
    rosbags' habit): every name in it exists, and every public class and function it
    defines is in it, so the API reference and a reader see the same face."""
    import importlib

    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        defined = {n.name for n in tree.body if isinstance(
            n, (ast.FunctionDef, ast.ClassDef)) and not n.name.startswith("_")}
        if path.name == "__main__.py" or (path.name == "__init__.py" and not defined):
            continue
        name = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        module = importlib.import_module(name.removesuffix(".__init__"))
        public = getattr(module, "__all__", None)
        if public is None:
            missing.append(f"{name}: no __all__")
            continue
        missing += [f"{name}: {n} is in __all__ but not defined" for n in public
                    if not hasattr(module, n)]
        missing += [f"{name}: {n} is public but not in __all__" for n in defined - set(public)]
    assert not missing, "\n".join(missing)


def test_every_layer_says_what_each_of_its_modules_is_for() -> None:
    """A layer's ``__init__`` docstring names every module of the layer (``:mod:`.name```), so
    that a reader opening the folder finds each one's job, and a new module must be placed."""
    unnamed = []
    for layer in sorted(LAYERS):
        folder = PACKAGE / layer
        doc = ast.get_docstring(ast.parse((folder / "__init__.py").read_text())) or ""
        unnamed += [f"{layer}/{p.name}" for p in sorted(folder.glob("*.py"))
                    if p.name != "__init__.py" and f":mod:`.{p.stem}`" not in doc]
    assert not unnamed, "not named by their layer's docstring: " + ", ".join(unnamed)


#: The longest a module and a class of the package may be [lines of code]: past them, a part has
#: more than one job. Docstrings do not count: every argument's description (python-control's
#: habit, :mod:`test_docstrings`) makes a part longer, not busier.
MAX_MODULE_LINES, MAX_CLASS_LINES = 400, 250


def _docstring_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) \
                and node.body and isinstance(node.body[0], ast.Expr) \
                and isinstance(node.body[0].value, ast.Constant) \
                and isinstance(node.body[0].value.value, str):
            doc = node.body[0]
            lines |= set(range(doc.lineno, (doc.end_lineno or doc.lineno) + 1))
    return lines


def test_no_module_and_no_class_outgrows_one_job() -> None:
    long = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        name = path.relative_to(PACKAGE).as_posix()
        tree = ast.parse(text)
        docs = _docstring_lines(tree)
        code = len(text.splitlines()) - len(docs)
        if code > MAX_MODULE_LINES:
            long.append(f"{name}: {code} lines of code")
        for node in ast.walk(tree):
            if isinstance(node, ast.ClassDef) and node.end_lineno is not None:
                size = len(set(range(node.lineno, node.end_lineno + 1)) - docs)
                if size > MAX_CLASS_LINES:
                    long.append(f"{name}: class {node.name}: {size} lines of code")
    assert not long, "\n".join(long)


@pytest.mark.parametrize("layer", sorted(set(LAYERS) - {"testing"}))
def test_a_layer_re_exports_every_public_name_its_modules_define(layer: str) -> None:
    """``from blade_rig_sim.<layer> import X`` is the module's own X, for every X a module of
    the layer lists and defines (names two modules define, or a module's own name, excepted)."""
    import importlib

    from blade_rig_sim.faces import public_names

    package = importlib.import_module(f"blade_rig_sim.{layer}")
    faced = set(package.__all__)
    modules = [p for p in sorted((PACKAGE / layer).glob("*.py")) if p.stem != "__init__"]
    counts: dict[str, int] = {}
    for path in modules:
        for name in public_names(path):
            counts[name] = counts.get(name, 0) + 1
    assert faced == {n for n, k in counts.items() if k == 1} - {p.stem for p in modules}
    for path in modules:
        module = importlib.import_module(f"blade_rig_sim.{layer}.{path.stem}")
        for name in set(public_names(path)) & faced:
            assert getattr(package, name) is getattr(module, name), (layer, name)
    with pytest.raises(AttributeError, match="no attribute"):
        package.no_such_name  # noqa: B018
