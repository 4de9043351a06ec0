"""Sphinx configuration of the blade_rig_sim docs (``make docs``; warnings are errors)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS.parent))

project = "blade_rig_sim"
author = "blade_rig_sim developers"
release = re.search(r"<version>([^<]+)</version>",
                    (DOCS.parent / "package.xml").read_text()).group(1)  # type: ignore[union-attr]
version = release

#: MathJax is served from the built site itself (sphinx-mathjax-offline): the docs work offline.
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax",
              "sphinx-mathjax-offline", "generated"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3
source_suffix = {".md": "markdown"}
exclude_patterns = ["_build", "paper-*/report.md", "_ext"]
nitpicky = True
#: Types of other packages: their inventories cannot be fetched here (no network), so a
#: reference to them is plain text; every reference into this package must resolve.
nitpick_ignore_regex = [
    ("py:.*", r"(numpy|collections|pathlib|argparse|matplotlib|rclpy|mcap|dask|subprocess|"
              r"concurrent|typing|types|io|asyncio|websockets|control|scipy|rosbags|tqdm|"
              r"http|socket|ssl|enum|datetime|re|os|threading|selectors|json|builtin_interfaces|"
              r"sensor_msgs|std_msgs|diagnostic_msgs|rcl_interfaces|_pytest|pytest|struct|abc|"
              r"str|npt|builtins|pythonfmu|pythonfmu3|fmpy)(\..*)?"),
    # private helpers and type variables in a public signature: named, deliberately undocumented
    ("py:.*", r"blade_rig_sim\.[\w.]*\._\w+|blade_rig_sim\.[\w.]*\.\w+T"),
    # type aliases as the signatures spell them (annotations are strings in this package)
    ("py:class", r"Path|FloatArray|ParamValue|Client|Case|Direction|Vector|Quaternion|Color|"
                 r"Shape|np\.\w+|_\w+"),
]
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
napoleon_numpy_docstring = True
napoleon_google_docstring = False
#: numpydoc's type words, and the package's own short names, as the references they stand for.
napoleon_preprocess_types = True


def _package_classes() -> dict[str, str]:
    """Each class the package's modules define and name in ``__all__``, by its short name
    (where that name is one class's only), so that ``config : SimConfig`` links."""
    import importlib
    import inspect
    import pkgutil

    import blade_rig_sim

    found: dict[str, set[str]] = {}
    for info in pkgutil.walk_packages(blade_rig_sim.__path__, "blade_rig_sim."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name, None)
            if inspect.isclass(obj) and obj.__module__ == module.__name__:
                found.setdefault(name, set()).add(f"{module.__name__}.{name}")
    return {name: paths.pop() for name, paths in found.items() if len(paths) == 1}


napoleon_type_aliases = {
    **_package_classes(),
    "callable": "collections.abc.Callable", "mapping": "collections.abc.Mapping",
    "sequence": "collections.abc.Sequence", "array_like": "numpy.typing.ArrayLike",
    "iterable": "collections.abc.Iterable", "collection": "collections.abc.Collection",
    "Path": "pathlib.Path", "ParamValue": "blade_rig_sim.model.parameter_table.ParamValue",
}
napoleon_google_docstring = False
html_theme = "furo"
html_static_path = ["_static"]
html_css_files = ["tables.css"]
html_title = f"blade_rig_sim {release}"

