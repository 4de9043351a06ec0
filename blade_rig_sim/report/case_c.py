"""The paper's §8, case C (freeplay and stall).

Figs. 9–15 and claims C1, C3–C8, with the C1 calibration (``--sensitivity``).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from functools import partial

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.sections import internal_section
from blade_rig_sim.analysis.summary import classify
from blade_rig_sim.files import write_text
from blade_rig_sim.model.params import PARAMETERS, SimConfig
from blade_rig_sim.model.presets import UNFORCED
from blade_rig_sim.report import calibration, figures
from blade_rig_sim.report.collect import (
    DEG,
    LAMBDA_MIN,
    MOVING,
    Report,
    current_calibration,
    lco_speeds,
    plain,
)
from blade_rig_sim.report.nearest import Finding, Neighbourhood, nearest, with_evidence
from blade_rig_sim.report.searches import (
    UNITS,
    around,
    chaos_evidence,
    forced_search,
    map_kinds,
    map_search,
    map_stats,
)

__all__ = ["c1", "fig9", "fig10_11", "fig12_15", "fig13_14"]


def fig9(rep: Report) -> None:
    """Fig. 9: case C's motion over θ0 × U, unforced (claim C3).

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    thetas = np.arange(0.0, 17.0, 2.0 if rep.quick else 1.0)
    speeds = np.array([10.0, 14.0, 18.0, 22.0])
    tt, uu = np.meshgrid(thetas, speeds, indexing="ij")
    cfg = rep.preset("C", theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.05,
                     initial__phi_dot_radps=0.0)
    res = rep.sweep(cfg, duration_s=20.0, transient_s=14.0, airspeed_mps=uu.ravel(),
                theta0_rad=np.radians(tt.ravel()))
    mu = res.mu.reshape(tt.shape)
    osc = (res.mu_pp > MOVING).reshape(tt.shape)
    rep.figure("fig09_mu_vs_theta0", "Fig. 9 — case C: μ vs θ0, φ(0) = 0.05 rad",
               figures.mu_vs_theta0(thetas, speeds, mu, osc),
               f"{thetas.size} θ0 × {speeds.size} speeds, 20 s runs, μ over the last 6 s")
    grows = bool(np.all(np.diff(mu[:4, 0]) > -1e-6))
    div22 = bool(np.all(~np.isfinite(mu[thetas > 11, -1])))
    rep.claim("C3", "μ grows with θ0 and U; divergent for U ≳ 22 and θ0 > 11°",
              grows and div22, mu_U10=mu[:, 0].tolist(), mu_U22=mu[:, -1].tolist(),
              theta0_deg=thetas.tolist())


_IC_LABELS = {"phi": "φ(0) [rad]", "phi_dot": "φ'(0) [rad/s]", "beta": "β(0) [rad]",
              "beta_dot": "β'(0) [rad/s]"}


def _ic_map(rep: Report, name: str, title: str, cfg: SimConfig, x: str, y: str,
            xr: float, yr: float) -> dict[str, float]:
    n = 12 if rep.quick else 64
    gx, gy = np.linspace(-xr, xr, n), np.linspace(-yr, yr, n)
    xx, yy = np.meshgrid(gx, gy)
    rows: dict[str, npt.ArrayLike] = {k: 0.0 for k in ("beta", "beta_dot", "phi", "phi_dot")}
    rows[x], rows[y] = xx.ravel(), yy.ravel()
    duration = 40.0 if rep.quick else 110.0
    res = rep.sweep(cfg, duration_s=duration, transient_s=10.0, lyapunov="undecided",
                    beta=rows["beta"], beta_dot=rows["beta_dot"], phi=rows["phi"],
                    phi_dot=rows["phi_dot"])
    kind = map_kinds(res.classify())
    fig = figures.ic_map(gx, gy, kind, (_IC_LABELS[x], _IC_LABELS[y]))
    rep.figure(name, title, fig, f"{n} × {n} initial conditions, {duration:g} s each, 10 s "
               f"transient; chaotic = not periodic and λ1 > {LAMBDA_MIN:g}/s (Benettin, every "
               "period)")
    return map_stats(kind, xx.ravel(), yy.ravel())


def fig10_11(rep: Report) -> None:
    """Figs. 10 and 11: case C's initial-condition maps at U = 12 m/s (claim C4).

    Parameters
    ----------
    rep : Report
        The report the figures and their claims go into.
    """
    cfg = rep.preset("C", airspeed_mps=12.0, theta0_deg=1.0, theta_s_deg=1.5, freq_hz=11.0)
    windows = {"pitch": ("phi", "phi_dot", 0.8, 80.0), "flap": ("beta", "beta_dot", 0.8, 80.0)}
    pitch = _ic_map(rep, "fig10_ic_map_pitch", "Fig. 10 — case C IC map, pitch (U = 12)", cfg,
                    *windows["pitch"])
    flap = _ic_map(rep, "fig11_ic_map_flap", "Fig. 11 — case C IC map, flap (U = 12)", cfg,
                   *windows["flap"])
    rep.claim("C4", "U = 12, θ0 = 1°, θs = 1.5°, 11 Hz: chaos more sensitive to flap ICs",
              _c4({"pitch": pitch, "flap": flap}), "the §7.3 class per map cell",
              search=lambda: map_search(rep, {"U": 12.0, "theta0_deg": 1.0}, windows, _c4,
                                         theta_s_deg=1.5, freq_hz=11.0), pitch=pitch, flap=flap)


def _c4(maps: dict[str, dict[str, float]]) -> bool:
    return maps["flap"]["chaotic_fraction"] > maps["pitch"]["chaotic_fraction"]


def _c6(maps: dict[str, dict[str, float]]) -> bool:
    pitch = maps["pitch"]
    first = pitch["chaotic_in_first_quadrant"] / max(pitch["chaotic_total"], 1.0)
    return pitch["chaotic_total"] > 0 and first > 0.5 and maps["flap"]["chaotic_total"] == 0


def _c8(maps: dict[str, dict[str, float]]) -> bool:
    return maps["pitch"]["chaotic_fraction"] > 0.5


def fig13_14(rep: Report) -> None:
    """Figs. 13 and 14: case C's initial-condition maps at U = 16 m/s, θ0 = 9° (claim C6).

    Parameters
    ----------
    rep : Report
        The report the figures and their claims go into.
    """
    cfg = rep.preset("C", airspeed_mps=16.0, theta0_deg=9.0, theta_s_deg=3.0, freq_hz=11.0)
    windows = {"pitch": ("phi", "phi_dot", 0.8, 80.0), "flap": ("beta", "beta_dot", 0.4, 40.0)}
    pitch = _ic_map(rep, "fig13_ic_map_pitch", "Fig. 13 — case C IC map, pitch (U = 16, "
                    "θ0 = 9°)", cfg, *windows["pitch"])
    flap = _ic_map(rep, "fig14_ic_map_flap", "Fig. 14 — case C IC map, flap (U = 16, θ0 = 9°)",
                   cfg, *windows["flap"])
    rep.claim("C6", "U = 16, θ0 = 9°: pitch-map chaos mostly in the first quadrant; flap map "
              "without chaos", _c6({"pitch": pitch, "flap": flap}),
              search=lambda: map_search(rep, {"U": 16.0, "theta0_deg": 9.0}, windows, _c6,
                                         theta_s_deg=3.0, freq_hz=11.0),
              pitch=pitch, flap=flap)
    at18 = _ic_map(rep, "fig13b_ic_map_pitch_u18", "Case C IC map, pitch, U = 18 (claim C8)",
                   cfg.with_values(airspeed_mps=18.0), *windows["pitch"])
    rep.claim("C8", "U = 18 in that configuration: chaos dominates", _c8({"pitch": at18}),
              search=lambda: map_search(rep, {"U": 18.0, "theta0_deg": 9.0},
                                         {"pitch": windows["pitch"]}, _c8, theta_s_deg=3.0,
                                         freq_hz=11.0), pitch=at18)


def fig12_15(rep: Report) -> None:
    """Figs. 12 and 15: case C's single runs from the paper's initial conditions (claims C5, C7).

    Parameters
    ----------
    rep : Report
        The report the figures and their claims go into.
    """
    for fig_id, claim_id, phi0, phid0, cfg_kw, expect in (
        ("fig12", "C5", 0.1, -5.0, {"airspeed_mps": 12.0, "theta0_deg": 1.0,
                                     "theta_s_deg": 1.5}, 2200),
        ("fig15", "C7", 0.5, 40.0, {"airspeed_mps": 16.0, "theta0_deg": 9.0,
                                     "theta_s_deg": 3.0}, 2372),
    ):
        rec = rep.trajectory("C", 110.0, freq_hz=11.0, initial__phi_rad=phi0,
                             initial__phi_dot_radps=phid0, **cfg_kw)
        sec = internal_section(rec)
        motion = classify(rec).motion
        rep.figure(f"{fig_id}_internal_clock", f"Fig. {fig_id[3:]} — internal clock (β = 0), "
                   f"φ(0) = {phi0}, φ'(0) = {phid0}", figures.section(sec.phi * DEG, sec.phi_dot))
        rep.claim(claim_id, f"internal clock: {expect} points in 100 s, chaotic",
                  motion == "chaotic", search=partial(_search_internal, rep, cfg_kw, phi0, phid0),
                  points=int(sec.phi.size), motion=motion)


def _search_internal(rep: Report, cfg_kw: dict[str, float], phi0: float,
                     phid0: float) -> Finding:
    """C5/C7: chaos near the run's initial condition (and a little off its U, θ0)."""
    reach = (0.1, 10.0) if not rep.quick else (0.05, 5.0)
    where, res, classes = forced_search(
        rep, "C", {"U": cfg_kw["airspeed_mps"], "theta0_deg": cfg_kw["theta0_deg"],
                   "phi0": phi0, "phid0": phid0},
        {"phi0": around(phi0, 0.05, reach[0]), "phid0": around(phid0, 5.0, reach[1])},
        theta_s_deg=cfg_kw["theta_s_deg"], freq_hz=11.0)
    found = nearest(where, [c == "chaotic" for c in classes])
    if found.index is None:
        return found
    s = found.setting
    at = rep.trajectory("C", 110.0, freq_hz=11.0, airspeed_mps=s["U"], theta0_deg=s["theta0_deg"],
                        theta_s_deg=cfg_kw["theta_s_deg"], initial__phi_rad=s["phi0"],
                        initial__phi_dot_radps=s["phid0"])
    return with_evidence(found, **chaos_evidence(res, classes, found.index),
                         internal_clock_points=int(internal_section(at).phi.size))

def c1(rep: Report) -> None:
    """Claim C1 with the report's ONERA constants.

    With ``sensitivity``, the σ_m × α_m × e2 grid of :mod:`blade_rig_sim.report.calibration` over
    MODEL.md's ranges, ranked by closeness to C1.

    Parameters
    ----------
    rep : Report
        The report the claim goes into.
    """
    used = current_calibration(rep).variants[0]
    (phi1, ref1), (phi2, ref2) = calibration.C1_POINTS

    def search() -> Finding:
        speeds = around(calibration.C1_AIRSPEED_MPS, 0.5 if rep.quick else 0.25, 3.0)
        ics = np.array([phi for phi, _ in calibration.C1_POINTS])
        res = rep.sweep(rep.preset("C", **UNFORCED), duration_s=calibration.DURATION_S,
                        transient_s=calibration.TRANSIENT_S,
                        airspeed_mps=np.repeat(speeds, ics.size), phi=np.tile(ics, speeds.size))
        mu, lco = res.mu.reshape(speeds.size, ics.size), res.lco.reshape(speeds.size, ics.size)
        errors = np.array([replace(used, mu_c1=tuple(m)).c1_error() for m in mu])
        found = nearest(Neighbourhood({"U": speeds}, {"U": calibration.C1_AIRSPEED_MPS}, UNITS,
                                      "both C1 runs LCOs with an RMS log error of μ below "
                                      "ln 1.05, as C1 is judged"),
                        lco.all(axis=1) & (errors < math.log(1.05)))
        if found.index is None:
            return found
        return with_evidence(found, mu_from_0_035=float(mu[found.index, 0]),
                             mu_from_0_05=float(mu[found.index, 1]),
                             c1_rms_log_error=float(errors[found.index]))

    rep.claim("C1", f"case C, θ0 = 0, U = 12: μ = {ref1} from φ(0) = {phi1}, {ref2} from {phi2}",
              used.c1_error() < math.log(1.05),
              "a calibration target (MODEL.md §9.3): the paper's ONERA moment constants are "
              "unknown; `--sensitivity` ranks σ_m, α_m, e2", search=search,
              mu_from_0_035=used.mu_c1[0],
              mu_from_0_05=used.mu_c1[1], c1_rms_log_error=used.c1_error(),
              sigma_m=used.sigma_m, alpha_m=used.alpha_m, e2=used.e2)
    if not rep.sensitivity:
        return
    lo = [float(PARAMETERS[k].default) for k in calibration.KEYS]  # MODEL.md §9.3's ranges
    grids = (np.linspace(lo[0], 0.0, 4 if rep.quick else 9),
             np.linspace(lo[1], 1.0, 3 if rep.quick else 6),
             np.array([lo[2], -0.07] if rep.quick else [lo[2], -0.3, -0.07]))
    speeds = lco_speeds(rep)
    cal = calibration.calibrate(calibration.grid(*grids), speeds, base=rep.overrides,
                                client=rep.client, progress=rep.progress,
                                arithmetic=rep.arithmetic)
    ranked = cal.ranked()
    write_text(rep.out / "sensitivity.json", json.dumps(
        {"onset_A_mps": cal.onset_a_mps, "speeds_mps": speeds.tolist(),
         "variants": [plain({**v.__dict__, "c1_error": v.c1_error(),
                              "keeps_C2": v.keeps_c2(cal.onset_a_mps)}) for v in ranked]},
        indent=2))
    sig, alp, e2s = (np.asarray(g, np.float64) for g in grids)
    lookup = {(v.sigma_m, v.alpha_m, v.e2): v for v in cal.variants}
    cells = [[[lookup[(s_, a, e2)] for s_ in sig] for a in alp] for e2 in e2s]
    error = np.array([[[v.c1_error() for v in row] for row in panel] for panel in cells])
    notes = [[[f"{v.mu_c1[1]:.2f}" + ("" if v.keeps_c2(cal.onset_a_mps) else " ✗C2")
               for v in row] for row in panel] for panel in cells]
    rep.figure("sensitivity_c1", "C1 sensitivity to the ONERA moment constants (case C, U = 12)",
               figures.sensitivity(sig, alp, e2s, error, notes),
               f"{sig.size} σ_m × {alp.size} α_m × {e2s.size} e2; each: μ from the two C1 ICs "
               f"and the LCO onset on {speeds.size} speeds (40 s runs)")
    best = ranked[0]
    rep.sections.append("\n".join([
        "## Calibration of C1 (`--sensitivity`)", "",
        f"Case A's LCO onset: {cal.onset_a_mps:g} m/s. Closest to C1 (C2 kept, then LCOs "
        "before static runs, then the error): "
        f"σ_m = {best.sigma_m:.4g}, α_m = {best.alpha_m:.4g}, e2 = {best.e2:g} "
        f"(μ = {best.mu_c1[0]:.3f} / {best.mu_c1[1]:.3f} against {ref1} / {ref2}).", "",
        "| σ_m | α_m | e2 | μ from 0.035 | μ from 0.05 | motion | C1 RMS log error | "
        "onset [m/s] | keeps C2 |", "|---|---|---|---|---|---|---|---|---|",
        *(f"| {v.sigma_m:.4g} | {v.alpha_m:.4g} | {v.e2:g} | {v.mu_c1[0]:.3f} | "
          f"{v.mu_c1[1]:.3f} | {'LCO' if v.lco_c1 else 'static'} | {v.c1_error():.3f} | "
          f"{v.onset_mps:g} | "
          f"{'yes' if v.keeps_c2(cal.onset_a_mps) else 'no'} |" for v in ranked[:10]),
        "", f"All {len(ranked)} variants: `sensitivity.json`.", ""]))
