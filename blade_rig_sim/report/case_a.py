"""The paper's §5–6, case A (freeplay, linear aerodynamics).

Figs. 2–6 and claims eq-5.2, A1–A8, F1, F2, C2.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.amplitude import run_amplitude, steady_window, window_amplitude
from blade_rig_sim.analysis.classify import Classification
from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.sections import Section, external_section
from blade_rig_sim.analysis.signals import Recording
from blade_rig_sim.analysis.summary import classify
from blade_rig_sim.model import flutter
from blade_rig_sim.model.freeplay import net_static_moment, static_equilibria
from blade_rig_sim.model.params import Case, ParamValue
from blade_rig_sim.model.presets import UNFORCED
from blade_rig_sim.report import calibration, figures
from blade_rig_sim.report.collect import DEG, Report, current_calibration, lco_speeds
from blade_rig_sim.report.nearest import Finding, Neighbourhood, nearest, with_evidence
from blade_rig_sim.report.searches import FLOOR, QUICK_FLOOR, UNITS, around, swept_search
from blade_rig_sim.report.sweeps import SweepJob, SweepResult

__all__ = ["A2_MU", "FOLD_MU", "fig2", "fig3", "fig4", "fig5", "fig6", "forced_run",
           "last_phase_plane"]


#: Claim A2's limit-cycle amplitude at U = 10 m/s (the paper, MODEL.md §7).
A2_MU = 1.979


def fig2(rep: Report) -> None:
    """Fig. 2: the net static moment with freeplay against φ, at four speeds and two θ0.

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    model = rep.preset("A").model
    phi = np.radians(np.linspace(-4, 4, 801))
    panels = {theta0: {u: net_static_moment(model, phi, u, math.radians(theta0))
                       for u in (0.0, 10.0, 15.0, 20.0)} for theta0 in (0.0, 3.0)}
    rep.figure("fig02_static_moment", "Fig. 2 — net static moment with freeplay",
               figures.static_moment(phi * DEG, panels))
    eq = static_equilibria(model, 10.0, 0.0)
    rep.claim("eq-5.2", "static equilibria φ_p± = ±1.037 φ_a at U = 10, θ0 = 0 (eq. 16)",
              abs(max(eq) / model.freeplay.phi_a_rad - 1.0372) < 1e-3,
              phi_p_over_phi_a=max(eq) / model.freeplay.phi_a_rad)


#: μ below which a case-A run sits at the fold (Figs. 3, 5): the cycle barely outside the gap
#: (μ = 1 at its edge); the LCOs of U ≥ 11 m/s have μ > 2.
FOLD_MU = 1.25


def _lco_points(rep: Report, theta0_deg: float) -> dict[str, SweepResult]:
    """Cases A and C from φ(0) = 0.1 rad at every speed of :func:`lco_speeds` (Figs. 3 and 5)."""
    def compute() -> dict[str, SweepResult]:
        speeds = lco_speeds(rep)
        jobs = [SweepJob.of(rep.preset(case, **{**UNFORCED, "theta0_deg": theta0_deg}),
                            duration_s=20.0, transient_s=14.0, airspeed_mps=speeds,
                            phi=np.full(speeds.size, 0.1)) for case in ("A", "C")]
        return dict(zip(("A", "C"), rep.sweeps(jobs), strict=True))
    points: dict[str, SweepResult] = rep.memo(("lco", theta0_deg), compute)
    return points


def _lco_plotted(speeds: npt.NDArray[np.float64],
                 points: dict[str, SweepResult]) -> figures.LcoPoints:
    """The LCO points of :func:`_lco_points` as the figures take them: (U, μ) per case."""
    return {case: (speeds[res.lco], res.mu[res.lco]) for case, res in points.items()}


def _df_curve(rep: Report) -> flutter.DescribingFunctionCurve:
    mu = np.concatenate([np.linspace(1.02, 2.0, 25 if rep.quick else 60),
                         np.geomspace(2.05, 30, 20 if rep.quick else 60)])
    curve: flutter.DescribingFunctionCurve = rep.memo(
        "df", lambda: flutter.describing_function_curve(rep.preset("A").model, mu))
    return curve


def fig3(rep: Report) -> None:
    """DF curves and time-integration LCO points, cases A and C.

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    model = rep.preset("A").model
    curve = _df_curve(rep)
    mu = curve.mu
    speeds = lco_speeds(rep)
    points = _lco_points(rep, 0.0)
    lin = flutter.flutter_speed(model)
    fig = figures.flutter_vs_mu(mu, curve.flutter_mps, curve.divergence_mps,
                                _lco_plotted(speeds, points), lin)
    rep.figure("fig03_flutter_vs_mu", "Fig. 3 — flutter and divergence speed vs μ (θ0 = 0)", fig,
               f"DF: {mu.size} values of μ; time integration: U = {speeds[0]:g}…{speeds[-1]:g} "
               f"m/s every {speeds[1] - speeds[0]:g}, 20 s runs from φ(0) = 0.1, μ over the last "
               "6 s")
    fold_mu, fold_u = curve.fold
    rep.claim("A7", "with freeplay the flutter speed is below the linear one, at every μ",
              bool(np.all(curve.flutter_mps < lin)), fold_mu=fold_mu, fold_u=fold_u,
              linear_flutter_mps=lin)
    df10 = flutter.lco_amplitude(model, 10.0)
    rep.claim("A2-DF", f"describing function at U = 10: μ = {A2_MU:g}", abs(df10 - A2_MU) < 0.02,
              mu=df10)
    current = current_calibration(rep)
    onset_a, onset_c = current.onset_a_mps, current.variants[0].onset_mps
    rep.claim("C2", "case C critical (LCO-onset) speed above case A's", onset_c > onset_a,
              f"LCO from φ(0) = {calibration.ONSET_PHI0_RAD} rad after "
              f"{calibration.TRANSIENT_S:g} s, on a {speeds[1] - speeds[0]:g} m/s grid",
              onset_A_mps=onset_a, onset_C_mps=onset_c)
    res_a = points["A"]
    band = (speeds >= 12) & (speeds <= 22)
    rep.claim("A3", "U > 13 m/s: LCO (cases A and C), here from φ(0) = 0.1 for U = 12–22",
              bool(np.all((~res_a.diverged[band]) & (res_a.mu_pp[band] > 1.5))),
              mu_pp=res_a.mu_pp[band].tolist(), speeds=speeds[band].tolist())


def _stable_branch(hb: flutter.BiasedBalance, u_linear: float) -> tuple[
        npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(U, μ) of the stable LCO branch, dU_F/dμ > 0.

    From the largest amplitude down while U keeps falling (solutions at the linear U_F, small
    oscillations about the deflected equilibrium, are left out).
    """
    keep = hb.airspeed_mps < u_linear - 1e-3
    order = np.argsort(-hb.amplitude_rad[keep])
    u, mu = hb.airspeed_mps[keep][order], hb.mu[keep][order]
    stop = next((i for i in range(1, u.size) if u[i] > u[i - 1]), u.size)
    return u[:stop][::-1], mu[:stop][::-1]


def fig5(rep: Report) -> None:
    """Biased harmonic balance at θ0 = 3° (§6.4) with time-integration points, cases A and C.

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    model = rep.preset("A").model
    theta0 = math.radians(3.0)
    amps = np.radians(np.geomspace(0.02, 25.0, 40 if rep.quick else 120))
    hb_speeds = np.arange(0.5, 30.0, 0.25 if rep.quick else 0.1)
    hb = flutter.biased_balance(model, theta0, amps, hb_speeds)
    lin = flutter.flutter_speed(model)
    u_branch, mu_branch = _stable_branch(hb, lin)
    speeds = lco_speeds(rep)
    points = _lco_points(rep, 3.0)
    fig = figures.biased_balance(hb.airspeed_mps, hb.mu, u_branch, mu_branch,
                                 _lco_plotted(speeds, points), lin,
                                 flutter.divergence_speed(model))
    rep.figure("fig05_flutter_vs_mu_theta3", "Fig. 5 — instability boundary, case A, θ0 = 3°",
               fig, f"harmonic balance: {amps.size} amplitudes × {hb_speeds.size} speeds; time "
               "integration as Fig. 3")
    a3, a0 = points["A"], _lco_points(rep, 0.0)["A"]
    lco3, lco0 = a3.lco, a0.lco
    band = lco3 & (speeds >= 12) & (speeds <= 22)
    hb_error = np.abs(np.interp(speeds[band], u_branch, mu_branch) / a3.mu[band] - 1)
    df_error = np.abs(_df_curve(rep).stable_lco(speeds[band]) / a0.mu[band] - 1)
    worst3 = float(hb_error.max()) if hb_error.size else math.inf
    worst0 = float(df_error.max()) if df_error.size else math.inf
    # at the fold the cycle barely leaves the gap (μ below FOLD_MU) and whether a 20 s run
    # ends on it turns on rounding (MODEL.md §9.2): those speeds are not compared
    decided = (a3.mu >= FOLD_MU) & (a0.mu >= FOLD_MU)
    same_pattern = bool(np.array_equal(lco3 & decided, lco0 & decided)
                        and np.array_equal(a3.diverged, a0.diverged))
    rep.claim("A8", "θ0 = 3°: the time-integration points are similar to Fig. 3's",
              same_pattern and worst3 < worst0 + 0.05,
              "the same speeds give an LCO and divergence as at θ0 = 0 (away from the fold, "
              f"μ ≥ {FOLD_MU}), and over U = 12–22 the biased harmonic balance is as close to "
              "time integration as the describing function is in Fig. 3 (within 5 points)",
              lco_speeds=speeds[lco3].tolist(),
              max_hb_error_theta3=worst3, max_df_error_theta0=worst0,
              mu_theta3=a3.mu[band].tolist(), mu_theta0=a0.mu[band].tolist(),
              not_compared_at_the_fold=speeds[~decided].tolist())


def _search_a4(rep: Report) -> Finding:
    """A4's chaos near the fold: 40 s runs from φ(0) = 0.1 over U, refined where classes change.

    The runs are unforced, so the internal clock (the maxima of φ) decides, with λ1 where it
    does not.
    """
    search, res = swept_search(
        rep, rep.preset("A", **UNFORCED), {"U": around(9.5, 0.25, 1.5)},
        lambda coords: {"airspeed_mps": coords["U"], "phi": np.full(coords["U"].size, 0.1)},
        {"U": QUICK_FLOOR["U"] / 4 if rep.quick else FLOOR["U"]}, duration_s=40.0)
    found = nearest(Neighbourhood.of_search(search, {"U": 9.5}, UNITS, "§7.3 chaotic as in A4 "
                                            "(40 s from φ(0) = 0.1, 10 s transient, maxima "
                                            "of φ, λ1 where they do not decide)"),
                    [c == "chaotic" for c in search.classes])
    if found.index is None:
        return replace(found, evidence={"motions_seen": sorted(set(search.classes))})
    return with_evidence(found, motion=search.classes[found.index],
                         mu=float(res.mu[found.index]),
                         lyapunov_per_s=float(res.lyapunov_per_s[found.index]),
                         motions_seen=sorted(set(search.classes)))


def _search_a2(rep: Report) -> Finding:
    """A2's LCO with μ = A2_MU across the fold: 20 s runs from φ(0) = 0.1 over U."""
    speeds = around(10.0, 0.1 if rep.quick else 0.02, 1.0)
    res = rep.sweep(rep.preset("A", **UNFORCED), duration_s=20.0, transient_s=14.0,
                    airspeed_mps=speeds, phi=np.full(speeds.size, 0.1))
    found = nearest(Neighbourhood({"U": speeds}, {"U": 10.0}, UNITS, "an LCO (bounded, "
                                  f"μ_pp > {DEFAULTS.lco_mu_pp:g}) with μ within 5 % of "
                                  f"{A2_MU:g}, 20 s runs, μ over the last 6 s"),
                    res.lco & (np.abs(res.mu / A2_MU - 1) < 0.05))
    if found.index is None:
        return found
    return with_evidence(found, mu=float(res.mu[found.index]),
                         mu_pp=float(res.mu_pp[found.index]))


def fig4(rep: Report) -> None:
    """Fig. 4: case A unforced below and above flutter (claim A2).

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    results, panels = {}, []
    for u in (9.5, 20.0):
        rec = rep.trajectory("A", 40.0, airspeed_mps=u, initial__phi_rad=0.1, **UNFORCED)
        w = rec.last(10.0)
        panels.append((f"U = {u:g} m/s, φ(0) = 0.1", rec.phi[w] * DEG, rec.phi_dot[w]))
        results[u] = (classify(rec, lyapunov=False).motion,
                      window_amplitude(rec.phi[w], rec.phi_a)[0])
    rep.figure("fig04_phase_planes", "Fig. 4 — case A phase planes, last 10 s",
               figures.phase_planes(panels))
    cls95, mu95 = results[9.5]
    rep.claim("A4", "U = 9.5, φ(0) = 0.1: bounded chaotic motion", cls95 == "chaotic",
              "MODEL.md §9.2 expects this to differ: the fold lies near 10.1 m/s here",
              search=lambda: _search_a4(rep), motion=cls95, mu=mu95)
    cls20, mu20 = results[20.0]
    rep.claim("A5", "U = 20, φ(0) = 0.1: bounded periodic LCO", cls20.startswith("periodic"),
              motion=cls20, mu=mu20)
    a1 = rep.trajectory("A", 20.0, airspeed_mps=10.0, initial__phi_rad=0.03, **UNFORCED)
    mu1 = run_amplitude(a1.phi, a1.phi_a)[0]
    rep.claim("A1", "U = 10, φ(0) ≤ 0.045: static equilibrium, μ ≈ 1.04",
              abs(mu1 - 1.04) < 0.01 and float(np.std(a1.phi[steady_window(a1.t.size)]))
              < DEFAULTS.static_std_rad, mu=mu1)
    mu2 = {}
    for u in (10.0, 10.3):
        a2 = rep.trajectory("A", 20.0, airspeed_mps=u, initial__phi_rad=0.1, **UNFORCED)
        mu2[u] = run_amplitude(a2.phi, a2.phi_a)[0]
    rep.claim("A2", f"U = 10, φ(0) > 0.045: LCO with μ = {A2_MU:g}",
              abs(mu2[10.0] / A2_MU - 1) < 0.05,
              "here the fold lies near 10.1 m/s (MODEL.md §9.1): at U = 10 the run settles on "
              f"φ_p; at 10.3 m/s it is an LCO with μ = {mu2[10.3]:.3f} "
              f"({100 * (mu2[10.3] / A2_MU - 1):+.1f} %)", search=lambda: _search_a2(rep),
              mu=mu2[10.0], mu_at_10_3=mu2[10.3])
    div = rep.trajectory("A", 20.0, airspeed_mps=24.5, initial__phi_rad=0.1, **UNFORCED)
    rep.claim("A6", "U ≥ 24.5: no bounded motion", div.diverged, t_diverged_s=div.t[-1])


def forced_run(rep: Report, case: Case, **kw: ParamValue) -> tuple[
        Recording, Section, Classification]:
    """110 s of a forced run from rest, as in Figs. 6 and 8.

    The recording, its external-clock section and its §7.3 class.

    Parameters
    ----------
    rep : Report
        The report (its overrides and cache).
    case : str
        ``A``, ``B`` or ``C``.
    **kw : ParamValue
        Settings of the run beyond the preset's, by flat key.
    """
    rec = rep.trajectory(case, 110.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0, **kw)
    return rec, external_section(rec), classify(rec)


def last_phase_plane(rec: Recording) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """φ [deg] and φ' [rad/s] over a forced run's last 5 s (the left panel of Figs. 6, 8).

    Parameters
    ----------
    rec : Recording
        The forced run.
    """
    w = rec.last(5.0)
    return rec.phi[w] * DEG, rec.phi_dot[w]


def fig6(rep: Report) -> None:
    """Fig. 6: case A forced at U = 8 m/s, θs = 1.5°, 10 Hz (claim A4).

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    rec, sec, summary = forced_run(rep, "A", airspeed_mps=8.0, theta0_deg=0.0, theta_s_deg=1.5,
                                   freq_hz=10.0)
    rep.figure("fig06_forced_case_a", "Fig. 6 — case A forced, U = 8, θs = 1.5°, 10 Hz",
               figures.forced_run(*last_phase_plane(rec), (sec.phi * DEG, sec.phi_dot),
                                  ("φ [deg]", "φ' [rad/s]")))
    ev = summary.evidence
    rep.claim("F1", "case A, U = 8, θs = 1.5°, 10 Hz: chaotic, diffuse 1000-point section",
              summary.motion == "chaotic" and (ev.distinct_points or 0) >= 500,
              motion=summary.motion, section_points=ev.section_points,
              distinct_points=ev.distinct_points, lyapunov_per_s=ev.lyapunov_per_s,
              phi_range_deg=[float(sec.phi.min() * DEG), float(sec.phi.max() * DEG)])
    hi = classify(rep.trajectory("A", 60.0, airspeed_mps=22.0, theta0_deg=0.0, theta_s_deg=1.5,
                                 freq_hz=10.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0))
    rep.claim("F2", "near the high flutter speed the forced response is periodic (U = 22 here)",
              hi.motion.startswith("periodic"), motion=hi.motion)
