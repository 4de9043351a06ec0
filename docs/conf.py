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
nitpicky = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
napoleon_numpy_docstring = True
napoleon_google_docstring = False
html_theme = "furo"
html_title = f"blade_rig_sim {release}"
#: A type hint ``type`` (the builtin) is looked up among the attributes named ``type`` of four
#: classes; the builtin is meant, so the ambiguity is not a broken reference.
suppress_warnings = ["ref.python"]
