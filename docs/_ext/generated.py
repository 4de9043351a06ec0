"""Pages written from the project's own data when the docs build: the architecture (from the
layer table ``tests/test_layers.py`` enforces and each module's docstring), the API reference
(every module of the package), the results (from the reports' ``claims.json``) and the HIL
reference (the sensors' parameters, the presets, the fault kinds and the bench's table from
``docs/hil/results.json``). Nothing on them is typed by hand, so they cannot drift."""

from __future__ import annotations

import ast
import json
from pathlib import Path
from typing import Any

DOCS = Path(__file__).resolve().parent.parent
REPO = DOCS.parent
OUT = DOCS / "_generated"
#: The committed reports: directory → what they are.
REPORTS = {
    "paper-full": "full grids, ONERA set `default`",
    "paper-calibrated": "full grids, ONERA set `calibrated`",
    "paper-petot-e2": "full grids, ONERA set `petot-e2`",
    "paper-quick": "quick grids (what the tests run), ONERA set `default`",
}


def _summary(path: Path) -> str:
    """The first sentence of a module's docstring, on one line."""
    doc = ast.get_docstring(ast.parse(path.read_text())) or ""
    text = " ".join(doc.split("\n\n")[0].split())
    return text.replace("|", "\\|")


def _modules() -> list[tuple[str, list[Path]]]:
    """The package's modules by layer, the base modules first (``__init__`` left out)."""
    from tests.test_layers import BASE, LAYERS, PACKAGE

    groups = [("base", sorted(p for p in PACKAGE.glob("*.py") if p.stem in BASE))]
    groups += [(layer, sorted((PACKAGE / layer).glob("*.py"))) for layer in LAYERS]
    return [(name, [p for p in paths if p.stem != "__init__"]) for name, paths in groups]


def _module_name(path: Path) -> str:
    return ".".join(path.relative_to(REPO).with_suffix("").parts)


def _heading(layer: str) -> str:
    return f"`{layer}`" if layer == "base" else f"`{layer}/`"


def architecture() -> str:
    from tests.test_layers import BASE, LAYERS, RESTRICTED

    lines = ["# Architecture", "",
             "The package is layered by folder along one data flow: parameters → model → "
             "stepper → rig node or sweep → bags → analysis → plots → report. A layer imports "
             "only the layers it lists here (and the base modules); `tests/test_layers.py` "
             "reads every module's imports and fails on any other, on a cycle, and on the "
             "third-party packages only some modules may use. This page is written from that "
             "test's table and from each module's docstring when the docs build.", "",
             "## Layers", "", "| layer | may import |", "|---|---|"]
    for layer, allowed in LAYERS.items():
        lines.append(f"| `{layer}/` | {', '.join(f'`{a}`' for a in sorted(allowed)) or '—'} |")
    lines += ["", "Base modules, below every layer: "
              + ", ".join(f"`{b}.py`" for b in sorted(BASE)) + ".", "",
              "Third-party packages only some modules may import: " + "; ".join(
                  f"`{pkg}` in {', '.join(f'`{o}`' for o in owners)}"
                  for pkg, owners in RESTRICTED.items()) + ".", "", "## Modules", ""]
    for name, paths in _modules():
        lines += [f"### {_heading(name)}", "", "| module | what it is |", "|---|---|"]
        lines += [f"| {{py:mod}}`{_module_name(p)}` | {_summary(p)} |" for p in paths]
        lines.append("")
    return "\n".join(lines)


def api() -> str:
    """The API reference's index: each layer's modules, one page each, with their summaries."""
    lines = ["# API reference", "", "Generated from the docstrings by autodoc: one page per "
             "module, by layer (the [architecture](architecture.md) says what may import what).",
             "", "```{py:class} type", ":no-index-entry:", "", "Python's builtin `type`, as the "
             "signatures of these pages name it.", "```", ""]
    for name, paths in _modules():
        lines += [f"## {_heading(name)}", "", "| module | what it is |", "|---|---|"]
        lines += [f"| [`{_module_name(p)}`](api/{_module_name(p)}.md) | {_summary(p)} |"
                  for p in paths]
        lines += ["", "```{toctree}", ":hidden:", "",
                  *(f"api/{_module_name(p)}" for p in paths), "```", ""]
    return "\n".join(lines)


def module_pages() -> dict[str, str]:
    """One page per module: its title, and autodoc's account of it."""
    return {_module_name(p): f"# `{_module_name(p)}`\n\n```{{eval-rst}}\n.. automodule:: "
            f"{_module_name(p)}\n```\n" for _, paths in _modules() for p in paths}


def _value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def results() -> str:
    lines = ["# Results", "",
             "Each claim of the paper (the [specification](../MODEL.md), §7) with the verdict "
             "`blade-rig paper` gave it, read from the committed reports' `claims.json` when "
             "the docs build. A claim that *differs* carries, where the report searched, the "
             "nearest setting at which the paper's behaviour appears.", ""]
    for folder, what in REPORTS.items():
        claims = json.loads((DOCS / folder / "claims.json").read_text())
        counts: dict[str, int] = {}
        for c in claims:
            counts[c["verdict"]] = counts.get(c["verdict"], 0) + 1
        lines += [f"## `docs/{folder}`: {what}", "",
                  f"{len(claims)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items())
                  + ".", "", "| claim | statement | verdict | ours |", "|---|---|---|---|"]
        for c in claims:
            ours = ", ".join(f"{k} = {_value(v)}" for k, v in c["ours"].items()
                             if not isinstance(v, (list, dict)))
            detail = f" — {c['detail']}" if c.get("detail") else ""
            cell = f"**{c['verdict']}**{detail}".replace("|", "\\|")
            lines.append(f"| {c['id']} | {c['statement'].replace('|', chr(92) + '|')} | {cell} "
                         f"| {ours.replace('|', chr(92) + '|')} |")
        lines.append("")
    lines += ["## The figures (full grids, set `default`)", ""]
    for png in sorted((DOCS / "paper-full").glob("*.png")):
        lines += [f"### {png.stem}", "", f"![{png.stem}](../paper-full/{png.name})", ""]
    return "\n".join(lines)


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|")


def _sci(x: float | None) -> str:
    return "–" if x is None else f"{x:.2g}"


def hil() -> str:
    from blade_rig_sim.rig.faults import KINDS
    from blade_rig_sim.rig.sensors import REALISTIC, SENSOR_PARAMETERS

    lines = ["# HIL reference", "",
             "The sensors' parameters, the `realistic` preset, the kinds of `rig.faults` and "
             "the suppressor's results under each, written from `blade_rig_sim.rig.sensors`, "
             "`blade_rig_sim.rig.faults` and `docs/hil/results.json` (`make bench-hil`) when "
             "the docs build. The [HIL guide](../guide/hil.md) says how to use them.", "",
             "## Sensor parameters", "", "| parameter | default | unit | meaning |",
             "|---|---|---|---|"]
    for key, spec in SENSOR_PARAMETERS.items():
        default = spec.default if spec.default != "" else "''"
        lines.append(f"| `{key}` | `{default}` | {spec.unit or '–'} | {_cell(spec.doc)} "
                     f"({_cell(spec.range_text())}) |")
    lines += ["", "## The `realistic` preset", "",
              "`rig.sensors.preset: realistic`: these values, each typical of the part named "
              "(datasheet figures, not one rig's measurements); every other parameter at its "
              "default.", "", "| parameter | value | where it comes from |", "|---|---|---|"]
    lines += [f"| `{v.key}` | `{v.value}` | {_cell(v.source)} |" for v in REALISTIC]
    lines += ["", "## Fault kinds", "",
              "Each entry of `rig.faults` is `{\"kind\": …, \"at_s\": …, \"for_s\": …}` and "
              "the kind's fields; `at_s` absent: when the list is set; `for_s` absent: to the "
              "end of the run.", "", "| kind | acts on | what it does | fields |",
              "|---|---|---|---|"]
    for kind in KINDS.values():
        fields = "; ".join(
            f"`{f.key}`{' (optional)' if f.key in kind.optional else ''}: {f.doc}"
            + (f" [{f.unit}]" if f.unit else "") + f", {f.range_text()}" for f in kind.fields)
        lines.append(f"| `{kind.name}` | {kind.target} | {_cell(kind.doc)} | "
                     f"{_cell(fields) or '–'} |")
    results = DOCS / "hil" / "results.json"
    if results.exists():
        doc = json.loads(results.read_text())
        setting = doc["setting"]
        lines += ["", "## The suppressor under each", "",
                  f"`flutter_suppressor` in lockstep against the rig, case A at U = "
                  f"{setting['flutter']['airspeed_mps']:g} m/s, switched on at "
                  f"{setting['controller']['start_time_s']:g} s, with a fixed "
                  f"{setting['rig']['command_delay_ms']:g} ms loop delay "
                  "(`rig.command_delay_ms`), so that any machine, loaded or not, gives these "
                  "numbers; each fault from "
                  f"{setting['fault_at_s']:g} s (the parked blade disturbed) unless the row "
                  "says from switch-on (a degraded loop asked to capture the cycle). μ_pp "
                  "before: the 2 s before switch-on; after: "
                  f"the steady window ({setting['dwell_s'] / 2:g}–{setting['dwell_s']:g} s, "
                  f"the fault and after it). It holds at ≥ {setting['holds_by']:g}× "
                  "reduction.", "",
                  "| run | sensors | μ_pp before → after | reduction | holds | latency p50 / "
                  "p99 [ms] | fallbacks |", "|---|---|---|---|---|---|---|"]
        for r in doc["rows"]:
            red = {None: "–", "inf": "∞ (parked)"}.get(r["reduction"]) or \
                f"{r['reduction']:.3g}×"
            lat = ("–" if r["latency_p50_ms"] is None else
                   f"{r['latency_p50_ms']:.2f} / {r['latency_p99_ms']:.2f}")
            lines.append(f"| {_cell(r['what'])} | {r['sensors']} | {_sci(r['mu_pp_before'])} "
                         f"→ {_sci(r['mu_pp_after'])} | {red} | "
                         f"{'yes' if r['holds'] else '**no**'} | {lat} | "
                         f"{r['counts'].get('command_fallbacks', '–')} |")
        if (DOCS / "hil" / "gust.png").exists():
            lines += ["", "![a run with a 1 − cos gust](../hil/gust.png)"]
    return "\n".join(lines) + "\n"


#: The parameters a controller reads or is shaped by, in the order the controller page
#: explains them.
CONTROLLER_KEYS = ("airspeed_mps", "theta0_deg", "theta_s_deg", "freq_hz", "rig.publish_rate_hz",
                   "rig.servo.position_limit_deg", "rig.command_timeout_s", "rig.lockstep",
                   "rig.lockstep_timeout_s", "rig.first_answer_timeout_s",
                   "rig.wait_for_controller_s", "rig.command_delay_ms")


def controller_parameters() -> str:
    """The controller page's table of parameters, from the parameter table itself."""
    import math

    from blade_rig_sim.rig.parameters import ALL_PARAMETERS

    lines = ["| parameter | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for key in CONTROLLER_KEYS:
        s = ALL_PARAMETERS[key]
        doc = s.doc + (f" (the default is ±{math.radians(float(s.default)):.4f} rad)"
                       if key == "rig.servo.position_limit_deg" else "")
        lines.append(f"| `{key}` | `{s.default}` | {s.unit or '–'} | {s.range_text()} | "
                     f"{doc}{' (runtime)' if s.runtime else ''} |")
    return "\n".join(lines) + "\n"


def write(_app: Any = None) -> None:
    OUT.mkdir(exist_ok=True)
    for name, text in (("architecture", architecture()), ("api", api()),
                       ("controller_parameters", controller_parameters()),
                       ("results", results()), ("hil", hil())):
        _write_if_changed(OUT / f"{name}.md", text)
    pages = OUT / "api"
    pages.mkdir(exist_ok=True)
    wanted = module_pages()
    for stale in pages.glob("*.md"):  # a module that was moved or removed
        if stale.stem not in wanted:
            stale.unlink()
    for name, text in wanted.items():
        _write_if_changed(pages / f"{name}.md", text)


def _write_if_changed(path: Path, text: str) -> None:
    """Unchanged pages keep their time stamps, so sphinx rereads only what changed."""
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


#: The attributes' docstrings as written, while napoleon reads the docstrings of the rest.
_PROSE: dict[str, list[str]] = {}
_ATTRIBUTES = {"attribute", "data", "property"}


def _keep_prose(_app: Any, what: str, name: str, _obj: Any, _options: Any,
                lines: list[str]) -> None:
    """Before napoleon: keep an attribute's docstring (napoleon reads "text: more" as "type:
    text"; the package writes units and meanings as sentences, its types are annotations)."""
    if what in _ATTRIBUTES:
        _PROSE[name] = list(lines)


def _restore_prose(_app: Any, what: str, name: str, _obj: Any, _options: Any,
                   lines: list[str]) -> None:
    """After napoleon: the attribute's docstring as written."""
    if what in _ATTRIBUTES and name in _PROSE:
        lines[:] = _PROSE.pop(name)


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", write)
    app.connect("autodoc-process-docstring", _keep_prose, priority=400)  # napoleon's is 500
    app.connect("autodoc-process-docstring", _restore_prose, priority=600)
    return {"parallel_read_safe": True}
