"""``blade-rig paper``: the paper's figures and its claims (MODEL.md §7), reproduced or not.

Writes ``report.md``, one PNG per figure reproduced so far and ``claims.json`` (id, the paper's
statement, our numbers, a verdict). Sweeps and maps run on the batched stepper
(:mod:`blade_rig_sim.sweeps`); ``--quick`` uses coarse grids.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from blade_rig_sim import flutter
from blade_rig_sim.airfoil import static_curves
from blade_rig_sim.analysis import Recording, classify, external_section, internal_section
from blade_rig_sim.freeplay import net_static_moment, static_equilibria
from blade_rig_sim.params import Case, SimConfig, preset
from blade_rig_sim.stepper import simulate
from blade_rig_sim.sweeps import sweep

DEG = 180 / math.pi
STEADY = {"theta_s_deg": 0.0, "freq_hz": 0.0, "theta0_deg": 0.0, "initial__phi_dot_radps": 0.0}


@dataclass
class Claim:
    id: str
    statement: str
    ours: dict[str, Any]
    verdict: str  # reproduced | differs | not evaluated
    detail: str = ""


@dataclass
class Report:
    out: Path
    quick: bool
    claims: list[Claim] = field(default_factory=list)
    figures: list[tuple[str, Path]] = field(default_factory=list)

    def claim(self, cid: str, statement: str, ok: bool | None, detail: str = "",
              **ours: Any) -> None:
        verdict = "not evaluated" if ok is None else ("reproduced" if ok else "differs")
        self.claims.append(Claim(cid, statement, _plain(ours), verdict, detail))

    def figure(self, name: str, title: str, fig: Figure) -> None:
        path = self.out / f"{name}.png"
        fig.suptitle(title)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        self.figures.append((title, path))


def _plain(d: dict[str, Any]) -> dict[str, Any]:
    def conv(v: Any) -> Any:
        if isinstance(v, (np.floating, float)):
            return None if not math.isfinite(float(v)) else round(float(v), 5)
        if isinstance(v, (np.integer,)):
            return int(v)
        if isinstance(v, (list, tuple, np.ndarray)):
            return [conv(x) for x in v]
        return v
    return {k: conv(v) for k, v in d.items()}


def _run(case: Case, duration: float, **kw: Any) -> Recording:
    return Recording.from_trajectory(simulate(preset(case, **kw), duration))


# --- the figures --------------------------------------------------------------------------------
def fig2(rep: Report) -> None:
    model = preset("A").model
    phi = np.radians(np.linspace(-4, 4, 801))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    for ax, theta0 in zip(axes, (0.0, 3.0), strict=True):
        for u in (0.0, 10.0, 15.0, 20.0):
            ax.plot(phi * DEG, net_static_moment(model, phi, u, math.radians(theta0)),
                    label=f"U = {u:g} m/s")
        ax.axhline(0, color="k", lw=0.5)
        ax.set(xlabel="φ [deg]", ylabel="M_s − Q(θ0 + φ) [1/s²]", title=f"θ0 = {theta0:g}°")
        ax.legend()
    rep.figure("fig02_static_moment", "Fig. 2 — net static moment with freeplay", fig)
    eq = static_equilibria(model, 10.0, 0.0)
    rep.claim("eq-5.2", "static equilibria φ_p± = ±1.037 φ_a at U = 10, θ0 = 0 (eq. 16)",
              abs(max(eq) / model.freeplay.phi_a_rad - 1.0372) < 1e-3,
              phi_p_over_phi_a=max(eq) / model.freeplay.phi_a_rad)


def fig3(rep: Report) -> None:
    """DF curves and time-integration LCO points, cases A and C."""
    model = preset("A").model
    mu = np.concatenate([np.linspace(1.02, 2.0, 25 if rep.quick else 60),
                         np.geomspace(2.05, 30, 20 if rep.quick else 60)])
    curve = flutter.describing_function_curve(model, mu)
    speeds = np.arange(9.0, 25.0, 1.0 if rep.quick else 0.5)
    points = {}
    for case in ("A", "C"):
        cfg = preset(case, **STEADY)
        res = sweep(cfg, duration_s=20.0, transient_s=14.0, airspeed_mps=speeds,
                    phi=np.full(speeds.size, 0.1))
        points[case] = (speeds, res.mu, res.mu_pp, res.diverged)
    fig, ax = plt.subplots(figsize=(8, 5.5), layout="constrained")
    ax.plot(curve.flutter_mps, mu, label="U_F (describing function)")
    ax.plot(curve.divergence_mps, mu, label="U_D (describing function)")
    for case, marker in (("A", "o"), ("C", "s")):
        u, m, pp, div = points[case]
        lco = (~div) & (pp > 0.5)
        ax.plot(u[lco], m[lco], marker, mfc="none", label=f"time integration, case {case}")
    lin = flutter.flutter_speed(model)
    ax.axvline(lin, ls="--", color="gray", label=f"linear U_F = {lin:.2f} m/s")
    ax.set(xlabel="U [m/s]", ylabel="μ = φ_L/φ_a", yscale="log", xlim=(0, 55), ylim=(1, 30))
    ax.legend(fontsize=8)
    rep.figure("fig03_flutter_vs_mu", "Fig. 3 — flutter and divergence speed vs μ (θ0 = 0)", fig)
    fold_mu, fold_u = curve.fold
    rep.claim("A7", "with freeplay the flutter speed is below the linear one, at every μ",
              bool(np.all(curve.flutter_mps < lin)), fold_mu=fold_mu, fold_u=fold_u,
              linear_flutter_mps=lin)
    df10 = flutter.lco_amplitude(model, 10.0)
    rep.claim("A2-DF", "describing function at U = 10: μ = 1.979", abs(df10 - 1.979) < 0.02,
              mu=df10)
    onset = {}
    cases: tuple[Case, ...] = ("A", "C")
    for case in cases:  # from a small disturbance, after 30 s
        res = sweep(preset(case, **STEADY), duration_s=40.0, transient_s=30.0,
                    airspeed_mps=speeds, phi=np.full(speeds.size, 0.01))
        lco = (~res.diverged) & (res.mu_pp > 0.5)
        onset[case] = float(speeds[lco].min(initial=np.inf))
    rep.claim("C2", "case C critical (LCO-onset) speed above case A's", onset["C"] > onset["A"],
              f"LCO from φ(0) = 0.01 rad on a {speeds[1] - speeds[0]:g} m/s grid",
              onset_A_mps=onset["A"], onset_C_mps=onset["C"])
    u_a, _m, pp_a, div_a = points["A"]
    lco_band = (u_a >= 12) & (u_a <= 22)
    rep.claim("A3", "U > 13 m/s: LCO (cases A and C), here from φ(0) = 0.1 for U = 12–22",
              bool(np.all((~div_a[lco_band]) & (pp_a[lco_band] > 1.5))),
              mu_pp=pp_a[lco_band].tolist(), speeds=u_a[lco_band].tolist())


def fig4(rep: Report) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    results = {}
    for ax, u in zip(axes, (9.5, 20.0), strict=True):
        rec = _run("A", 40.0, airspeed_mps=u, initial__phi_rad=0.1, **STEADY)
        w = slice(rec.t.size - 10000, None)
        ax.plot(rec.phi[w] * DEG, rec.phi_dot[w], lw=0.5)
        ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title=f"U = {u:g} m/s, φ(0) = 0.1")
        results[u] = classify(rec, lyapunov=False)["class"], float(
            np.max(np.abs(rec.phi[w])) / math.radians(1))
    rep.figure("fig04_phase_planes", "Fig. 4 — case A phase planes, last 10 s", fig)
    cls95, mu95 = results[9.5]
    rep.claim("A4", "U = 9.5, φ(0) = 0.1: bounded chaotic motion", cls95 == "chaotic",
              "MODEL.md §9.2 expects this to differ: the fold lies near 10.1 m/s here",
              motion=cls95, mu=mu95)
    cls20, mu20 = results[20.0]
    rep.claim("A5", "U = 20, φ(0) = 0.1: bounded periodic LCO", cls20.startswith("periodic"),
              motion=cls20, mu=mu20)
    a1 = _run("A", 20.0, airspeed_mps=10.0, initial__phi_rad=0.03, **STEADY)
    mu1 = float(np.max(np.abs(a1.phi[-6000:])) / math.radians(1))
    rep.claim("A1", "U = 10, φ(0) ≤ 0.045: static equilibrium, μ ≈ 1.04",
              abs(mu1 - 1.04) < 0.01 and float(np.ptp(a1.phi[-6000:])) < 1e-6, mu=mu1)
    a2 = _run("A", 20.0, airspeed_mps=10.3, initial__phi_rad=0.1, **STEADY)
    mu2 = float(np.max(np.abs(a2.phi[-6000:])) / math.radians(1))
    rep.claim("A2", "U = 10, φ(0) > 0.045: LCO with μ = 1.979", None,
              "Checked at U = 10.3 m/s, because here the fold lies near 10.1 m/s (MODEL.md "
              f"§9.1); μ = {mu2:.3f} there", mu_at_10_3=mu2)
    div = simulate(preset("A", airspeed_mps=24.5, initial__phi_rad=0.1, **STEADY), 20.0)
    rep.claim("A6", "U ≥ 24.5: no bounded motion", div.diverged_at is not None,
              t_diverged_s=div.diverged_at)


def fig6(rep: Report) -> None:
    cfg = preset("A", airspeed_mps=8.0, theta0_deg=0.0, theta_s_deg=1.5, freq_hz=10.0,
                 initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
    rec = Recording.from_trajectory(simulate(cfg, 110.0))
    sec = external_section(rec)
    summary = classify(rec)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    w = slice(rec.t.size - 5000, None)
    axes[0].plot(rec.phi[w] * DEG, rec.phi_dot[w], lw=0.4)
    axes[0].set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title="phase plane, last 5 s")
    axes[1].plot(sec["phi"] * DEG, sec["phi_dot"], ".", ms=2)
    axes[1].set(xlabel="φ [deg]", ylabel="φ' [rad/s]",
                title=f"Poincaré, external clock, {sec['phi'].size} points")
    rep.figure("fig06_forced_case_a", "Fig. 6 — case A forced, U = 8, θs = 1.5°, 10 Hz", fig)
    ev = summary["evidence"]
    rep.claim("F1", "case A, U = 8, θs = 1.5°, 10 Hz: chaotic, diffuse 1000-point section",
              summary["class"] == "chaotic" and ev["distinct_points"] >= 500,
              motion=summary["class"], section_points=ev["section_points"],
              distinct_points=ev["distinct_points"], lyapunov_per_s=ev.get("lyapunov_per_s"),
              phi_range_deg=[float(sec["phi"].min() * DEG), float(sec["phi"].max() * DEG)])
    hi = classify(_run("A", 60.0, airspeed_mps=22.0, theta0_deg=0.0, theta_s_deg=1.5,
                       freq_hz=10.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0))
    rep.claim("F2", "near the high flutter speed the forced response is periodic (U = 22 here)",
              hi["class"].startswith("periodic"), motion=hi["class"])


def fig7(rep: Report) -> None:
    """Case B: lowest airspeed with a sustained oscillation from a small disturbance, vs θ0."""
    thetas = np.arange(0.0, 17.0, 4.0 if rep.quick else 1.0)
    speeds = np.arange(14.0, 34.0, 1.0 if rep.quick else 0.5)
    tt, uu = np.meshgrid(thetas, speeds, indexing="ij")
    cfg = preset("B", theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.01,
                 initial__phi_dot_radps=0.0)
    res = sweep(cfg, duration_s=20.0, transient_s=15.0, airspeed_mps=uu.ravel(),
                theta0_rad=np.radians(tt.ravel()))
    unstable = (res.diverged | (res.mu_pp > 0.05)).reshape(tt.shape)
    boundary = np.array([speeds[row].min() if row.any() else np.nan for row in unstable])
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.plot(thetas, boundary, "o-", label="time integration (this rig)")
    ref_t = [0, 4, 8, 10, 11, 12, 13, 14, 16]
    ref_u = [29.1, 28.8, 29.3, 25.0, 22.4, 19.4, 17.7, 17.1, 18.2]
    ax.plot(ref_t, ref_u, "s--", mfc="none", label="linearised boundary (MODEL.md §9.1)")
    ax.set(xlabel="θ0 [deg]", ylabel="U_F [m/s]")
    ax.legend()
    rep.figure("fig07_case_b_boundary", "Fig. 7 — case B instability boundary vs θ0", fig)
    ok = bool(np.isfinite(boundary[0]) and np.nanmin(boundary[thetas >= 12]) < boundary[0])
    rep.claim("B1", "case B flutter boundary falls as θ0 rises", ok,
              theta0_deg=thetas.tolist(), boundary_mps=boundary.tolist())


def fig9(rep: Report) -> None:
    thetas = np.arange(0.0, 17.0, 2.0 if rep.quick else 1.0)
    speeds = np.array([10.0, 14.0, 18.0, 22.0])
    tt, uu = np.meshgrid(thetas, speeds, indexing="ij")
    cfg = preset("C", theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.05,
                 initial__phi_dot_radps=0.0)
    res = sweep(cfg, duration_s=20.0, transient_s=14.0, airspeed_mps=uu.ravel(),
                theta0_rad=np.radians(tt.ravel()))
    mu = res.mu.reshape(tt.shape)
    osc = (res.mu_pp > 0.05).reshape(tt.shape)
    fig, ax = plt.subplots(figsize=(8, 5), layout="constrained")
    for j, u in enumerate(speeds):
        line = ax.plot(thetas, np.where(np.isfinite(mu[:, j]), mu[:, j], np.nan), "-",
                       label=f"U = {u:g} m/s")[0]
        ax.plot(thetas[osc[:, j]], mu[osc[:, j], j], "o", color=line.get_color())
    ax.set(xlabel="θ0 [deg]", ylabel="μ", yscale="log")
    ax.legend(title="markers: LCO")
    rep.figure("fig09_mu_vs_theta0", "Fig. 9 — case C: μ vs θ0, φ(0) = 0.05 rad", fig)
    grows = bool(np.all(np.diff(mu[:4, 0]) > -1e-6))
    div22 = bool(np.all(~np.isfinite(mu[thetas > 11, -1])))
    rep.claim("C3", "μ grows with θ0 and U; divergent for U ≳ 22 and θ0 > 11°",
              grows and div22, mu_U10=mu[:, 0].tolist(), mu_U22=mu[:, -1].tolist(),
              theta0_deg=thetas.tolist())


_CLASS_COLOURS = {"periodic": "#4c72b0", "chaotic": "#dd8452", "divergent": "#222222",
                  "other": "#bbbbbb"}


def _ic_map(rep: Report, name: str, title: str, cfg: SimConfig, x: str, y: str,
            xr: float, yr: float) -> dict[str, float]:
    n = 12 if rep.quick else 64
    gx, gy = np.linspace(-xr, xr, n), np.linspace(-yr, yr, n)
    xx, yy = np.meshgrid(gx, gy)
    rows: dict[str, npt.ArrayLike] = {k: 0.0 for k in ("beta", "beta_dot", "phi", "phi_dot")}
    rows[x], rows[y] = xx.ravel(), yy.ravel()
    duration = 40.0 if rep.quick else 110.0
    res = sweep(cfg, duration_s=duration, transient_s=10.0, progress=not rep.quick,
                beta=rows["beta"], beta_dot=rows["beta_dot"], phi=rows["phi"],
                phi_dot=rows["phi_dot"])
    classes = res.classify()
    kind = np.array([0 if c.startswith("periodic") or c == "static" else
                     1 if c == "chaotic" else 2 if c == "divergent" else 3 for c in classes])
    fig, ax = plt.subplots(figsize=(6.5, 5.5), layout="constrained")
    cmap = ListedColormap(list(_CLASS_COLOURS.values()))
    ax.pcolormesh(gx, gy, kind.reshape(n, n), cmap=cmap, vmin=-0.5, vmax=3.5, shading="nearest")
    unit = "rad/s" if x.endswith("dot") else "rad"
    ax.set(xlabel=f"{x}(0) [rad]", ylabel=f"{y}(0) [{unit if y.endswith('dot') else 'rad'}]")
    handles = [Rectangle((0, 0), 1, 1, color=c) for c in _CLASS_COLOURS.values()]
    ax.legend(handles, ["periodic/static", "chaotic", "divergent", "quasi-periodic/other"],
              loc="upper right", fontsize=8)
    rep.figure(name, title, fig)
    total = kind.size
    first = (xx.ravel() > 0) & (yy.ravel() > 0)
    return {"chaotic_fraction": float(np.mean(kind == 1)),
            "divergent_fraction": float(np.mean(kind == 2)),
            "chaotic_in_first_quadrant": float(np.sum((kind == 1) & first)),
            "chaotic_total": float(np.sum(kind == 1)), "points": float(total)}


def fig10_11(rep: Report) -> None:
    cfg = preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0)
    pitch = _ic_map(rep, "fig10_ic_map_pitch", "Fig. 10 — case C IC map, pitch (U = 12)", cfg,
                    "phi", "phi_dot", 0.8, 80.0)
    flap = _ic_map(rep, "fig11_ic_map_flap", "Fig. 11 — case C IC map, flap (U = 12)", cfg,
                   "beta", "beta_dot", 0.8, 80.0)
    rep.claim("C4", "U = 12, θ0 = 1°, θs = 1.5°, 11 Hz: chaos more sensitive to flap ICs",
              flap["chaotic_fraction"] > pitch["chaotic_fraction"],
              "distinct-points proxy per map cell (§7.3)", pitch=pitch, flap=flap)


def fig8(rep: Report) -> None:
    cfg = preset("B", airspeed_mps=20.4, theta0_deg=7.8, theta_s_deg=3.0, freq_hz=11.0,
                 initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
    rec = Recording.from_trajectory(simulate(cfg, 110.0))
    sec = external_section(rec)
    summary = classify(rec)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    w = slice(rec.t.size - 5000, None)
    axes[0].plot(rec.phi[w] * DEG, rec.phi_dot[w], lw=0.4)
    axes[0].set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title="pitch phase plane, last 5 s")
    axes[1].plot(sec["alpha_tip"] * DEG, sec["cl_tip"], ".", ms=2, color="tab:red")
    axes[1].set(xlabel="α at r̄ = 0.875 [deg]", ylabel="C_l [-]",
                title=f"Poincaré, external clock, {sec['phi'].size} points")
    rep.figure("fig08_case_b_forced", "Fig. 8 — case B, U = 20.4, θ0 = 7.8°, θs = 3°, 11 Hz",
               fig)
    alpha = rec.alpha[rec.t >= 10.0, -1] * DEG
    rep.claim("B2", "case B, U = 20.4, θ0 = 7.8°, θs = 3°, 11 Hz: chaotic; tip α spans −5…28°",
              summary["class"] == "chaotic", motion=summary["class"],
              lyapunov_per_s=summary["evidence"].get("lyapunov_per_s"),
              tip_alpha_range_deg=[float(alpha.min()), float(alpha.max())])


def fig13_14(rep: Report) -> None:
    cfg = preset("C", airspeed_mps=16.0, theta0_deg=9.0, theta_s_deg=3.0, freq_hz=11.0)
    pitch = _ic_map(rep, "fig13_ic_map_pitch", "Fig. 13 — case C IC map, pitch (U = 16, "
                    "θ0 = 9°)", cfg, "phi", "phi_dot", 0.8, 80.0)
    flap = _ic_map(rep, "fig14_ic_map_flap", "Fig. 14 — case C IC map, flap (U = 16, θ0 = 9°)",
                   cfg, "beta", "beta_dot", 0.4, 40.0)
    first = pitch["chaotic_in_first_quadrant"] / max(pitch["chaotic_total"], 1.0)
    rep.claim("C6", "U = 16, θ0 = 9°: pitch-map chaos mostly in the first quadrant; flap map "
              "without chaos", pitch["chaotic_total"] > 0 and first > 0.5
              and flap["chaotic_total"] == 0, pitch=pitch, flap=flap)
    at18 = _ic_map(rep, "fig13b_ic_map_pitch_u18", "Case C IC map, pitch, U = 18 (claim C8)",
                   cfg.with_values(airspeed_mps=18.0), "phi", "phi_dot", 0.8, 80.0)
    rep.claim("C8", "U = 18 in that configuration: chaos dominates", at18["chaotic_fraction"] > 0.5,
              pitch=at18)


def fig12_15(rep: Report) -> None:
    for fig_id, claim_id, phi0, phid0, cfg_kw, expect in (
        ("fig12", "C5", 0.1, -5.0, {"airspeed_mps": 12.0, "theta0_deg": 1.0,
                                     "theta_s_deg": 1.5}, 2200),
        ("fig15", "C7", 0.5, 40.0, {"airspeed_mps": 16.0, "theta0_deg": 9.0,
                                     "theta_s_deg": 3.0}, 2372),
    ):
        rec = _run("C", 110.0, freq_hz=11.0, initial__phi_rad=phi0, initial__phi_dot_radps=phid0,
                   **cfg_kw)
        sec = internal_section(rec)
        motion = classify(rec)["class"]
        fig, ax = plt.subplots(figsize=(6.5, 5), layout="constrained")
        ax.plot(sec["phi"] * DEG, sec["phi_dot"], ".", ms=2)
        ax.set(xlabel="φ [deg]", ylabel="φ' [rad/s]", title=f"{sec['phi'].size} points")
        rep.figure(f"{fig_id}_internal_clock", f"Fig. {fig_id[3:]} — internal clock (β = 0), "
                   f"φ(0) = {phi0}, φ'(0) = {phid0}", fig)
        rep.claim(claim_id, f"internal clock: {expect} points in 100 s, chaotic",
                  motion == "chaotic", points=int(sec["phi"].size), motion=motion)


def check_34hz(rep: Report) -> None:
    dcl = float(static_curves(math.radians(28.0)).dcl)
    f = (0.2 + 0.1 * dcl**2) * 20.4 / (2 * math.pi * 0.05)
    rep.claim("34Hz", "stall-model natural frequency at 28°, U = 20.4 m/s: 34 Hz",
              abs(f - 34.0) < 0.1, frequency_hz=f)


FIGURES: list[Callable[[Report], None]] = [fig2, fig3, fig4, fig6, fig7, fig8, fig9, fig10_11,
                                           fig12_15, fig13_14, check_34hz]
NOT_YET = {
    "A8": "Fig. 5 (biased harmonic balance, θ0 = 3°) is not implemented yet",
    "C1": "case C μ at U = 12 is a calibration target (MODEL.md §9.3); sensitivity sweep pending",
}


def build(out: Path, *, quick: bool) -> Report:
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(out, quick)
    t0 = time.perf_counter()
    for step in FIGURES:
        step(rep)
    for cid, why in NOT_YET.items():
        rep.claim(cid, "see MODEL.md §7", None, why)
    wall = time.perf_counter() - t0
    (out / "claims.json").write_text(json.dumps(
        [c.__dict__ for c in rep.claims], indent=2, ensure_ascii=False))
    lines = [f"# Tang & Dowell, reproduced ({'quick' if quick else 'full'} grids, "
             f"{wall:.0f} s wall)", "", "| claim | statement | verdict | ours |",
             "|---|---|---|---|"]
    for c in rep.claims:
        ours = ", ".join(f"{k}={v}" for k, v in c.ours.items() if not isinstance(v, (list, dict)))
        lines.append(f"| {c.id} | {c.statement} | **{c.verdict}** {c.detail} | {ours} |")
    lines.append("")
    for title, path in rep.figures:
        lines += [f"## {title}", "", f"![{title}]({path.name})", ""]
    (out / "report.md").write_text("\n".join(lines))
    return rep
