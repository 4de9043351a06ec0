"""The report's figures, drawn from plain numbers.

Matplotlib lives here and nowhere else in the report's sections.

Each function takes what a section computed (arrays in the units its labels state: angles
in degrees, speeds in m/s) and returns a :class:`~matplotlib.figure.Figure` of its own (no
pyplot state, so nothing is shared with dask's threads), which
:meth:`~blade_rig_sim.report.collect.Report.figure` titles and saves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

__all__ = ["BAND_COLOURS", "BRANCH_COLOURS", "CLASS_COLOURS", "Array", "LcoPoints",
           "biased_balance", "bifurcation_diagram", "boundary_vs_theta0", "flutter_vs_mu",
           "forced_run", "ic_map", "limiting", "mu_vs_theta0", "phase_planes", "section",
           "sensitivity", "static_moment", "subplots"]


Array = npt.NDArray[np.float64]
#: (airspeeds [m/s], μ) of time-integration LCO points, per case.
LcoPoints = Mapping[str, tuple[Array, Array]]
#: Colours of an initial-condition map's classes, in the order of ``report.searches.map_kinds``.
CLASS_COLOURS = {"periodic": "#4c72b0", "chaotic": "#dd8452", "divergent": "#222222",
                 "other": "#bbbbbb"}
_CLASS_NAMES = ["periodic/static", "chaotic", "divergent", "quasi-periodic/other"]


def subplots(*grid: int, figsize: tuple[float, float], **kw: Any) -> tuple[Figure, Any]:
    """A figure of its own in constrained layout, and ``Figure.subplots(*grid, **kw)``.

    Parameters
    ----------
    *grid : int
        Rows and columns, as ``Figure.subplots`` takes them.
    figsize : tuple
        The figure's size [in].
    **kw : object
        Further arguments of ``Figure.subplots``.
    """
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(*grid, **kw)


def static_moment(phi_deg: Array, panels: Mapping[float, Mapping[float, Array]]) -> Figure:
    """Fig. 2: the net static moment [1/s²] against φ, per θ0 [deg] (a panel) and U [m/s].

    Parameters
    ----------
    phi_deg : numpy.ndarray
        The pitch angles [deg].
    panels : mapping
        The net static moment [1/s²] by U [m/s], by θ0 [deg].
    """
    fig, axes = subplots(1, len(panels), figsize=(11, 4.5))
    for ax, (theta0, curves) in zip(axes, panels.items(), strict=True):
        for u, moment in curves.items():
            ax.plot(phi_deg, moment, label=f"U = {u:g} m/s")
        ax.axhline(0, color="k", lw=0.5)
        ax.set(xlabel="φ [deg]", ylabel="M_s − Q(θ0 + φ) [1/s²]", title=f"θ0 = {theta0:g}°")
        ax.legend()
    return fig


def _lco_points(ax: Any, points: LcoPoints) -> None:
    for (case, (u, mu)), marker in zip(points.items(), ("o", "s"), strict=True):
        ax.plot(u, mu, marker, mfc="none", label=f"time integration, case {case}")


def flutter_vs_mu(mu: Array, flutter_mps: Array, divergence_mps: Array, points: LcoPoints,
                  linear_flutter_mps: float) -> Figure:
    """Fig. 3: the describing function's U_F and U_D against μ, with LCO points.

    Parameters
    ----------
    mu : numpy.ndarray
        The amplitude ratios μ.
    flutter_mps : numpy.ndarray
        U_F at each [m/s].
    divergence_mps : numpy.ndarray
        U_D at each [m/s].
    points : mapping
        The time-integration LCO points: (U [m/s], μ) by case.
    linear_flutter_mps : float
        The linear flutter speed [m/s].
    """
    fig, ax = subplots(figsize=(8, 5.5))
    ax.plot(flutter_mps, mu, label="U_F (describing function)")
    ax.plot(divergence_mps, mu, label="U_D (describing function)")
    _lco_points(ax, points)
    ax.axvline(linear_flutter_mps, ls="--", color="gray",
               label=f"linear U_F = {linear_flutter_mps:.2f} m/s")
    ax.set(xlabel="U [m/s]", ylabel="μ = φ_L/φ_a", yscale="log", xlim=(0, 55), ylim=(1, 30))
    ax.legend(fontsize=8)
    return fig


def biased_balance(hb_mps: Array, hb_mu: Array, branch_mps: Array, branch_mu: Array,
                   points: LcoPoints, linear_flutter_mps: float,
                   divergence_mps: float) -> Figure:
    """Fig. 5: the biased harmonic balance's solutions and stable branch, with LCO points.

    Parameters
    ----------
    hb_mps : numpy.ndarray
        The airspeeds of the harmonic balance's solutions [m/s].
    hb_mu : numpy.ndarray
        Their amplitude ratios μ.
    branch_mps : numpy.ndarray
        The airspeeds of its stable branch [m/s].
    branch_mu : numpy.ndarray
        Its amplitude ratios μ.
    points : mapping
        The time-integration LCO points: (U [m/s], μ) by case.
    linear_flutter_mps : float
        The linear flutter speed [m/s].
    divergence_mps : float
        The divergence speed [m/s].
    """
    fig, ax = subplots(figsize=(8, 5.5))
    ax.plot(hb_mps, hb_mu, ".", ms=3, color="tab:blue",
            label="harmonic balance with bias: U_F(N1) = U")
    ax.plot(branch_mps, branch_mu, "-", color="tab:blue", lw=1, label="its stable branch")
    _lco_points(ax, points)
    ax.axvline(linear_flutter_mps, ls="--", color="gray",
               label=f"linear U_F = {linear_flutter_mps:.2f} m/s")
    ax.axvline(divergence_mps, ls=":", color="tab:orange",
               label=f"U_D = {divergence_mps:.2f} m/s: with bias the mean deflection φ0 → ∞ "
                     "there")
    ax.set(xlabel="U [m/s]", ylabel="μ = (|φ0| + A)/φ_a", yscale="log", xlim=(0, 55),
           ylim=(1, 30))
    ax.legend(fontsize=8)
    return fig


def phase_planes(panels: Sequence[tuple[str, Array, Array]]) -> Figure:
    """Fig. 4: pitch phase planes, one panel per (title, φ [deg], φ' [rad/s]).

    Parameters
    ----------
    panels : sequence of tuple
        (title, φ [deg], φ' [rad/s]) of each panel.
    """
    fig, axes = subplots(1, len(panels), figsize=(11, 5))
    for ax, (title, phi_deg, phi_dot) in zip(axes, panels, strict=True):
        ax.plot(phi_deg, phi_dot, lw=0.5)
        ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title=title)
    return fig


def forced_run(phi_deg: Array, phi_dot: Array, section: tuple[Array, Array],
               labels: tuple[str, str], colour: str | None = None) -> Figure:
    """Figs. 6, 8: the pitch phase plane of the last 5 s, and the external-clock section.

    Parameters
    ----------
    phi_deg : numpy.ndarray
        φ over the last 5 s [deg].
    phi_dot : numpy.ndarray
        φ' over the last 5 s [rad/s].
    section : tuple
        The external-clock section's (φ [deg], φ' [rad/s]).
    labels : tuple
        The two panels' titles.
    colour : str or None, optional
        The section points' colour; None: the default.
    """
    fig, axes = subplots(1, 2, figsize=(11, 5))
    axes[0].plot(phi_deg, phi_dot, lw=0.4)
    axes[0].set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title="pitch phase plane, last 5 s")
    axes[1].set(title=f"Poincaré, external clock, {section[0].size} points")
    axes[1].plot(*section, ".", ms=2, **({} if colour is None else {"color": colour}))
    axes[1].set(xlabel=labels[0], ylabel=labels[1])
    return fig


def boundary_vs_theta0(theta0_deg: Array, boundary_mps: Array,
                       reference: tuple[Sequence[float], Sequence[float]]) -> Figure:
    """Fig. 7: case B's instability boundary against θ0, with the linearised reference.

    Parameters
    ----------
    theta0_deg : numpy.ndarray
        The collective pitch of each boundary point [deg].
    boundary_mps : numpy.ndarray
        The boundary's airspeed there [m/s].
    reference : tuple
        The linearised reference: (θ0 [deg], U [m/s]).
    """
    fig, ax = subplots(figsize=(7, 5))
    ax.plot(theta0_deg, boundary_mps, "o-", label="time integration (this rig)")
    ax.plot(*reference, "s--", mfc="none", label="linearised boundary (MODEL.md §9.1)")
    ax.set(xlabel="θ0 [deg]", ylabel="U_F [m/s]")
    ax.legend()
    return fig


def mu_vs_theta0(theta0_deg: Array, speeds_mps: Array, mu: Array,
                 oscillating: npt.NDArray[np.bool_]) -> Figure:
    """Fig. 9: μ against θ0 per airspeed (columns of ``mu``), LCOs marked.

    Parameters
    ----------
    theta0_deg : numpy.ndarray
        The collective pitch of each row [deg].
    speeds_mps : numpy.ndarray
        The airspeed of each column [m/s].
    mu : numpy.ndarray
        μ [θ0, U].
    oscillating : numpy.ndarray
        Where the motion is an LCO [θ0, U].
    """
    fig, ax = subplots(figsize=(8, 5))
    for j, u in enumerate(speeds_mps):
        line = ax.plot(theta0_deg, np.where(np.isfinite(mu[:, j]), mu[:, j], np.nan), "-",
                       label=f"U = {u:g} m/s")[0]
        ax.plot(theta0_deg[oscillating[:, j]], mu[oscillating[:, j], j], "o",
                color=line.get_color())
    ax.set(xlabel="θ0 [deg]", ylabel="μ", yscale="log")
    ax.legend(title="markers: LCO")
    return fig


def ic_map(gx: Array, gy: Array, kind: npt.NDArray[np.int64], labels: tuple[str, str]) -> Figure:
    """Figs. 10, 11, 13, 14: the class of each initial condition (``kind`` on the grid).

    Parameters
    ----------
    gx : numpy.ndarray
        The grid's first initial condition.
    gy : numpy.ndarray
        The grid's second initial condition.
    kind : numpy.ndarray
        The class of each cell (:func:`~blade_rig_sim.report.searches.map_kinds`).
    labels : tuple
        The two axes' labels.
    """
    fig, ax = subplots(figsize=(6.5, 5.5))
    cmap = ListedColormap(list(CLASS_COLOURS.values()))
    ax.pcolormesh(gx, gy, kind.reshape(gy.size, gx.size), cmap=cmap, vmin=-0.5, vmax=3.5,
                  shading="nearest")
    ax.set(xlabel=labels[0], ylabel=labels[1])
    handles = [Rectangle((0, 0), 1, 1, color=c) for c in CLASS_COLOURS.values()]
    ax.legend(handles, _CLASS_NAMES, loc="upper right", fontsize=8)
    return fig


def section(phi_deg: Array, phi_dot: Array) -> Figure:
    """Figs. 12, 15: the internal-clock section's points.

    Parameters
    ----------
    phi_deg : numpy.ndarray
        φ of the section points [deg].
    phi_dot : numpy.ndarray
        φ' of the section points [rad/s].
    """
    fig, ax = subplots(figsize=(6.5, 5))
    ax.plot(phi_deg, phi_dot, ".", ms=2)
    ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title=f"{phi_deg.size} points")
    return fig


def limiting(speeds_mps: Array, theta0_deg: Sequence[float],
             variants: Mapping[str, tuple[Array, npt.NDArray[np.bool_]]]) -> Figure:
    """Case B above its boundary.

    Per stall-law variant and θ0 (a panel), the largest μ over U (``amplitude[θ0, U]``) and where
    every run diverged (``dead[θ0, U]``, × at the top).

    Parameters
    ----------
    speeds_mps : numpy.ndarray
        The airspeeds [m/s].
    theta0_deg : sequence of float
        The collective pitch of each panel [deg].
    variants : mapping
        (largest μ, every run diverged), each [θ0, U], by stall-law variant.
    """
    fig, axes = subplots(1, len(theta0_deg), figsize=(15, 4.8), sharey=True)
    for label, (amplitude, dead) in variants.items():
        for k, (ax, theta0) in enumerate(zip(axes, theta0_deg, strict=True)):
            line = ax.plot(speeds_mps, amplitude[k], "-", label=label)[0]
            ax.plot(speeds_mps[dead[k]], np.full(dead[k].sum(), 40.0), "x",
                    color=line.get_color())
            ax.set(title=f"θ0 = {theta0:g}°", xlabel="U [m/s]", yscale="log", ylim=(0.5, 50))
    axes[0].set(ylabel="μ = max|φ|/φ_a over the last 10 s (× at top: diverged)")
    axes[-1].legend(fontsize=8)
    return fig


def sensitivity(sigma_m: Array, alpha_m: Array, e2: Array, error: Array,
                notes: Sequence[Sequence[Sequence[str]]]) -> Figure:
    """C1's error over σ_m × α_m, one panel per e2.

    ``error[e2, α_m, σ_m]``, each cell's ``notes`` written on it.

    Parameters
    ----------
    sigma_m : numpy.ndarray
        The σ_m axis.
    alpha_m : numpy.ndarray
        The α_m axis.
    e2 : numpy.ndarray
        The e2 axis (one panel each).
    error : numpy.ndarray
        C1's error [e2, α_m, σ_m].
    notes : sequence of sequence of sequence of str
        The text written on each cell [e2][α_m][σ_m].
    """
    fig, axes = subplots(1, e2.size, figsize=(4.5 * e2.size, 4.2), squeeze=False)
    extent = ((sigma_m[0], sigma_m[-1], alpha_m[0], alpha_m[-1])
              if sigma_m.size > 1 and alpha_m.size > 1 else None)
    images = []
    for i, (ax, e) in enumerate(zip(axes[0], e2, strict=True)):
        images.append(ax.imshow(error[i], origin="lower", aspect="auto", cmap="viridis_r", vmin=0,
                                vmax=1, extent=extent))
        for j, a in enumerate(alpha_m):
            for k, s in enumerate(sigma_m):
                ax.text(s, a, notes[i][j][k], ha="center", va="center", fontsize=6, color="w")
        ax.set(xlabel="σ_m", ylabel="α_m", title=f"e2 = {e:g}")
    fig.colorbar(images[-1], ax=axes[0].tolist(),
                 label="C1 RMS log error (text: μ from φ(0) = 0.05)")
    return fig


#: A bifurcation diagram's branch colours, by how its runs started.
BRANCH_COLOURS = {"fixed-ic": "k", "up": "tab:blue", "down": "tab:red"}
#: Its class bands' colours, by the class's kind.
BAND_COLOURS = {"periodic": "#dbe7f5", "chaotic": "#f8d9c4", "quasi-periodic": "#f3efb8",
                "divergent": "#c9c9c9", "static": "#ffffff", "unresolved": "#e6def0"}


def _kind(motion: str) -> str:
    return "periodic" if motion.startswith("periodic") else motion


def bifurcation_diagram(
    label: str, values: Array, branches: Mapping[str, tuple[Array, Array, Array]],
    bands: Sequence[tuple[str, float, float]], threshold_per_s: float,
    mark: float | None = None,
) -> Figure:
    """Section points φ [deg] and λ1 [1/s] against one parameter, with the class bands.

    ``branches`` maps a direction to (parameter per point, φ [deg] per point, λ1 per value);
    ``bands`` are (class, first, last value) runs of the first branch, drawn behind both
    panels; ``mark`` is the claim's setting.

    Parameters
    ----------
    label : str
        The parameter's axis label.
    values : numpy.ndarray
        The parameter's values.
    branches : mapping
        (parameter per point, φ [deg] per point, λ1 per value) by direction.
    bands : sequence of tuple
        (class, first, last value) runs of the first branch.
    threshold_per_s : float
        The λ1 above which a run is chaotic [1/s].
    mark : float or None, optional
        The claim's setting, marked; None: none.
    """
    fig, (top, bottom) = subplots(2, 1, figsize=(10, 7), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    half = 0.5 * float(np.min(np.diff(values))) if values.size > 1 else 0.5
    seen: set[str] = set()
    for motion, lo, hi in bands:
        kind = _kind(motion)
        for ax in (top, bottom):
            ax.axvspan(lo - half, hi + half, color=BAND_COLOURS.get(kind, "#eeeeee"), lw=0,
                       label=kind if ax is top and kind not in seen else None)
        seen.add(kind)
    for direction, (x, phi_deg, lyapunov) in branches.items():
        colour = BRANCH_COLOURS[direction]
        top.plot(x, phi_deg, ",", color=colour, alpha=0.6)
        top.plot([], [], ".", color=colour, label=f"section, {direction}")
        bottom.plot(values, lyapunov, ".-", color=colour, ms=2, lw=0.5)
    bottom.axhline(0.0, color="k", lw=0.5)
    bottom.axhline(threshold_per_s, color="k", lw=0.5, ls=":")
    if mark is not None:
        for ax in (top, bottom):
            ax.axvline(mark, color="tab:green", lw=1, ls="--",
                       label="the claim's setting" if ax is top else None)
    top.set(ylabel="φ at the section [deg]")
    bottom.set(xlabel=label, ylabel="λ1 [1/s]", xlim=(values[0] - half, values[-1] + half))
    top.legend(loc="upper left", fontsize=7, ncol=3)
    return fig
