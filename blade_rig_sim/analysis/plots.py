"""Figures of one run: time histories, phase planes, Poincaré sections, C_l–α loops, spectra.

Everything takes an :class:`~blade_rig_sim.analysis.signals.Recording`, so bags and ``simulate``
outputs give the same pictures. Angles are in degrees and their rates in degrees per second on
every axis; the amplitude spectrum is Hann-windowed and scaled so that a sine of amplitude a
shows a peak of a. A figure that has nothing to show says why on the figure, and in its PNG's
``Description`` (what a test or a script can read). matplotlib's Agg backend: no display needed.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

__all__ = ["DEG", "DPI", "MAX_LINE_POINTS", "MAX_ORBIT_S", "amplitude_spectrum", "fault_spans",
           "figure_note", "plot_comparison", "plot_recording", "run_title", "section_note"]


matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.sections import external_section, internal_section
from blade_rig_sim.analysis.signals import FloatArray, Recording
from blade_rig_sim.files import atomic_output, output_dir

DEG = 180.0 / math.pi
DPI = 110
MAX_LINE_POINTS = 40_000  # longer lines are thinned: Agg would need ~5 kB a point
MAX_ORBIT_S = 20.0  # phase planes and loops show at most the last 20 s


def run_title(rec: Recording) -> str:
    """A figure title for a recording: its case and operating point, or its file's name.

    Parameters
    ----------
    rec : Recording
        The recorded run.
    """
    if rec.config is None:
        return Path(rec.source).name or "recording"
    c = rec.config
    op = c.operating
    return (
        f"case {c.model.case}, U = {op.airspeed_mps:g} m/s, θ0 = {math.degrees(op.theta0_rad):g}°, "
        f"θs = {math.degrees(op.theta_s_rad):g}°, Ω = {rec.omega_radps / (2 * math.pi):g} Hz"
    )


def _save(fig: Figure, path: Path, title: str, note: str = "") -> Path:
    """Write ``fig`` with ``title`` wrapped to its width, and ``note`` in its metadata."""
    fig.suptitle(textwrap.fill(title, width=int(fig.get_figwidth() * 11)))
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=DPI, metadata={"Description": note} if note else None)
    plt.close(fig)
    return path


def figure_note(path: Path) -> str:
    """What a figure :func:`plot_recording` wrote says it cannot show ("" when it shows all).

    Parameters
    ----------
    path : Path
        A PNG :func:`plot_recording` wrote.
    """
    from PIL import Image

    with Image.open(path) as image:
        return str(getattr(image, "text", {}).get("Description", ""))


def section_note(points: int, rec: Recording, transient_s: float) -> str:
    """Why a Poincaré section of ``rec`` holds no points ("" when it holds some).

    Parameters
    ----------
    points : int
        The points the section holds.
    rec : Recording
        The run.
    transient_s : float
        The start of the run the analysis leaves out [s].
    """
    if points:
        return ""
    length = float(rec.t[-1] - rec.t[0])
    if length <= transient_s:
        return (f"no section points: the run is {length:.3g} s long and the analysis leaves "
                f"out its first {transient_s:g} s (a longer run, or analyze --transient)")
    return f"no section points: the motion does not cross the section after {transient_s:g} s"


def _say(ax: Axes, note: str) -> None:
    if note:
        ax.text(0.5, 0.5, textwrap.fill(note, 40), transform=ax.transAxes, ha="center",
                va="center", fontsize=10, color="0.3")


def amplitude_spectrum(x: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """The one-sided amplitude spectrum of ``x``: Hann-windowed, a sine of amplitude a → a.

    Parameters
    ----------
    x : numpy.ndarray
        Equally spaced samples; their mean is removed.
    dt : float
        The spacing [s].

    Returns
    -------
    numpy.ndarray, numpy.ndarray
        The frequencies [Hz] and the amplitudes, in the unit of ``x``.
    """
    window = np.hanning(x.size)
    amplitude: FloatArray = np.abs(np.fft.rfft((x - x.mean()) * window)) * 2.0 / window.sum()
    return np.fft.rfftfreq(x.size, dt).astype(np.float64), amplitude


def plot_recording(
    rec: Recording, out_dir: str | Path, transient_s: float = DEFAULTS.transient_s, *,
    switch_on_s: float | None = None,
) -> list[Path]:
    """Write every figure of a run into ``out_dir``; return their paths.

    Parameters
    ----------
    rec : Recording
        The run.
    out_dir : str or Path
        Where the figures go (made if missing).
    transient_s : float
        The start of the run the sections leave out [s].
    switch_on_s : float, optional
        When a controller switched on [s]: marked on the time history (default: the first
        external command's time, if any came).
    """
    out = output_dir(out_dir)
    title = run_title(rec)
    on = switch_on_s if switch_on_s is not None else rec.commanded_from_s
    paths = [_time_history(rec, out, title, on), _phase_planes(rec, out, title)]
    if rec.omega_radps > 0:
        paths.append(_external(rec, out, title, transient_s))
    paths.append(_internal(rec, out, title, transient_s))
    paths += [_cl_alpha(rec, out, title), _spectra(rec, out, title)]
    return paths


def _last(rec: Recording, fraction: float = DEFAULTS.window_fraction) -> slice:
    """The last ``fraction`` of the run, at most :data:`MAX_ORBIT_S` of it.

    An attractor traced thousands of times over draws no differently, only slower.
    """
    start = max(int(rec.t.size * (1 - fraction)),
                int(np.searchsorted(rec.t, rec.t[-1] - MAX_ORBIT_S)))
    return slice(start, rec.t.size, _stride(rec.t.size - start))


def _last_label(rec: Recording) -> str:
    w = _last(rec)
    return f"last {rec.t[-1] - rec.t[w.start]:.3g} s"


def _stride(n: int) -> int:
    return max(1, n // MAX_LINE_POINTS)


def _time_history(rec: Recording, out: Path, title: str, switch_on_s: float | None) -> Path:
    w = slice(None, None, _stride(rec.t.size))
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, layout="constrained")
    axes[0].plot(rec.t[w], rec.phi[w] * DEG, lw=0.8)
    axes[0].set_ylabel("pitch φ [deg]")
    axes[1].plot(rec.t[w], rec.beta[w] * DEG, lw=0.8, color="tab:orange")
    axes[1].set_ylabel("flap β [deg]")
    axes[2].plot(rec.t[w], rec.cl[w, -1], lw=0.8, label="C_l, tip strip")
    axes[2].plot(rec.t[w], rec.cm[w, -1], lw=0.8, label="C_m, tip strip")
    axes[2].set_ylabel("coefficient [-]")
    axes[2].set_xlabel("sim time t [s]")
    if switch_on_s is not None:
        for ax in axes:
            ax.axvline(switch_on_s, color="k", ls="--", lw=0.8)
        axes[2].plot([], [], color="k", ls="--", lw=0.8,
                     label=f"controller on, t = {switch_on_s:.3g} s")
    axes[2].legend(loc="upper right")
    for k, (start, end, kind) in enumerate(fault_spans(rec)):  # labels stepped down
        for ax in axes:
            ax.axvspan(start, end, color="tab:red", alpha=0.12, lw=0)
        axes[0].annotate(kind, (start, 0.98 - 0.08 * (k % 6)), xycoords=("data", "axes fraction"),
                         fontsize=7, va="top", color="tab:red")
    return _save(fig, out / "time_history.png", f"Time history — {title}")


def fault_spans(rec: Recording) -> list[tuple[float, float, str]]:
    """(start, end [s], kind) of each fault in the run; one still acting ends with the run.

    Parameters
    ----------
    rec : Recording
        The recorded run (its fault events).
    """
    open_at: dict[str, list[float]] = {}
    spans = []
    for t, phase, kind in rec.faults:
        if phase == "start":
            open_at.setdefault(kind, []).append(t)
        elif open_at.get(kind):
            spans.append((open_at[kind].pop(0), t, kind))
    spans += [(t, float(rec.t[-1]), kind) for kind, ts in open_at.items() for t in ts]
    return sorted(spans)


def _phase_planes(rec: Recording, out: Path, title: str) -> Path:
    w = _last(rec)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    axes[0].plot(rec.phi[w] * DEG, rec.phi_dot[w] * DEG, lw=0.5)
    axes[0].set(xlabel="φ [deg]", ylabel="φ' [deg/s]", title="pitch")
    axes[1].plot(rec.beta[w] * DEG, rec.beta_dot[w] * DEG, lw=0.5, color="tab:orange")
    axes[1].set(xlabel="β [deg]", ylabel="β' [deg/s]", title="flap")
    return _save(fig, out / "phase_planes.png", f"Phase planes, {_last_label(rec)} — {title}")


def _external(rec: Recording, out: Path, title: str, transient_s: float) -> Path:
    sec = external_section(rec, transient_s)
    note = section_note(sec.phi.size, rec, transient_s)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    axes[0].plot(sec.phi * DEG, sec.phi_dot * DEG, ".", ms=2.5)
    axes[0].set(xlabel="φ [deg]", ylabel="φ' [deg/s]",
                title=f"pitch, {sec.phi.size} points")
    axes[1].plot(sec.alpha_tip * DEG, sec.cl_tip, ".", ms=2.5, color="tab:red")
    axes[1].set(xlabel="α at r̄ = tip strip [deg]", ylabel="C_l [-]", title="C_l vs α, tip strip")
    for ax in axes:
        _say(ax, note)
    return _save(fig, out / "poincare_external.png",
                 f"Poincaré section, external clock (sin Ωt = 0, cos Ωt > 0) — {title}", note)


def _internal(rec: Recording, out: Path, title: str, transient_s: float) -> Path:
    sec = internal_section(rec, transient_s)
    note = section_note(sec.phi.size, rec, transient_s)
    fig, ax = plt.subplots(figsize=(6.5, 5), layout="constrained")
    ax.plot(sec.phi * DEG, sec.phi_dot * DEG, ".", ms=2.5, color="tab:green")
    ax.set(xlabel="φ [deg]", ylabel="φ' [deg/s]", title=f"{sec.phi.size} points")
    _say(ax, note)
    return _save(fig, out / "poincare_internal.png",
                 f"Poincaré section, internal clock (β = 0) — {title}", note)


def _cl_alpha(rec: Recording, out: Path, title: str) -> Path:
    w = _last(rec)
    n = rec.alpha.shape[1]
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.6), layout="constrained", squeeze=False)
    for i, ax in enumerate(axes[0]):
        ax.plot(rec.alpha[w, i] * DEG, rec.cl[w, i], lw=0.6)
        ax.set(xlabel="α [deg]", title=f"strip {i + 1}, r̄ = {(i + 0.5) / n:.3f}")
    axes[0][0].set_ylabel("C_l [-]")
    return _save(fig, out / "cl_alpha.png", f"C_l–α loops, {_last_label(rec)} — {title}")


def _spectra(rec: Recording, out: Path, title: str) -> Path:
    w = slice(rec.t.size // 2, rec.t.size)
    dt = float(np.median(np.diff(rec.t)))
    fig, ax = plt.subplots(figsize=(9, 4.5), layout="constrained")
    for x, label in ((rec.phi[w], "φ"), (rec.beta[w], "β")):
        freq, amplitude = amplitude_spectrum(x * DEG, dt)
        ax.semilogy(freq, amplitude + 1e-16, lw=0.8, label=label)
    ax.set(xlabel="frequency [Hz]", ylabel="amplitude [deg] (Hann window)", xlim=(0, 80))
    ax.legend()
    return _save(fig, out / "spectra.png", f"Amplitude spectra, last 50 % — {title}")


def plot_comparison(recs: dict[str, Recording], path: str | Path, mark_s: float | None = None
                    ) -> Path:
    """φ(t) of several recorded runs over each other (e.g. controller off / on).

    Parameters
    ----------
    recs : dict
        The runs by the label each has in the legend.
    path : str or Path
        The PNG to write.
    mark_s : float or None, optional
        A sim time to mark with a vertical line [s] (a controller's switch-on); None: none.
    """
    fig, ax = plt.subplots(figsize=(10, 4.5), layout="constrained")
    for label, rec in recs.items():
        w = slice(None, None, _stride(rec.t.size))
        ax.plot(rec.t[w], rec.phi[w] * DEG, lw=0.7, label=label)
    if mark_s is not None:
        ax.axvline(mark_s, color="k", ls="--", lw=0.8, label=f"controller on, t = {mark_s:g} s")
    ax.set(xlabel="sim time t [s]", ylabel="pitch φ [deg]")
    ax.legend(loc="upper right")
    first = next(iter(recs.values()))
    return _save(fig, Path(path), f"Pitch response — {run_title(first)}")
