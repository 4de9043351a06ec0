"""The generated pages the guides link to are committed, so that the links work in the
repository too; they must be what the docs build writes from the project's data today."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parent.parent / "docs"


def _generated():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("generated", DOCS / "_ext" / "generated.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["architecture", "api", "controller_parameters", "results",
                                  "hil"])
def test_a_committed_generated_page_is_what_the_build_writes(name: str) -> None:
    page = DOCS / "_generated" / f"{name}.md"
    assert page.read_text() == getattr(_generated(), name)(), (
        f"{page} is stale: make docs writes it anew; commit the result")
