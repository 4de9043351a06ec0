"""The paper's §7, case B (linear spring, ONERA stall).

Figs. 7 and 8, claims B1, B2, and the 34 Hz check of the stall model (§4.2).
"""

from __future__ import annotations

import math

import numpy as np

from blade_rig_sim.analysis.sections import after_transient
from blade_rig_sim.model.airfoil import static_curves
from blade_rig_sim.report import figures
from blade_rig_sim.report.case_a import forced_run, last_phase_plane
from blade_rig_sim.report.collect import DEG, MOVING, Report
from blade_rig_sim.report.nearest import Finding, nearest, with_evidence
from blade_rig_sim.report.searches import chaos_evidence, forced_search

__all__ = ["LINEARISED_BOUNDARY", "check_34hz", "fig7", "fig8"]


#: Case B's linearised flutter boundary, (θ0 [deg], U_F [m/s]) (MODEL.md §9.1).
LINEARISED_BOUNDARY = ((0, 4, 8, 10, 11, 12, 13, 14, 16),
                       (29.1, 28.8, 29.3, 25.0, 22.4, 19.4, 17.7, 17.1, 18.2))


def fig7(rep: Report) -> None:
    """Case B: lowest airspeed with a sustained oscillation from a small disturbance, vs θ0.

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    thetas = np.arange(0.0, 17.0, 4.0 if rep.quick else 1.0)
    speeds = np.arange(14.0, 34.0, 1.0 if rep.quick else 0.5)
    tt, uu = np.meshgrid(thetas, speeds, indexing="ij")
    cfg = rep.preset("B", theta_s_deg=0.0, freq_hz=0.0, initial__phi_rad=0.01,
                     initial__phi_dot_radps=0.0)
    res = rep.sweep(cfg, duration_s=20.0, transient_s=15.0, airspeed_mps=uu.ravel(),
                theta0_rad=np.radians(tt.ravel()))
    unstable = (res.diverged | (res.mu_pp > MOVING)).reshape(tt.shape)
    boundary = np.array([speeds[row].min() if row.any() else np.nan for row in unstable])
    fig = figures.boundary_vs_theta0(thetas, boundary, LINEARISED_BOUNDARY)
    rep.figure("fig07_case_b_boundary", "Fig. 7 — case B instability boundary vs θ0", fig,
               f"{thetas.size} θ0 × {speeds.size} speeds ({speeds[1] - speeds[0]:g} m/s), 20 s "
               f"runs from φ(0) = 0.01; unstable if divergent or μ_pp > {MOVING:g} after 15 s")
    ok = bool(np.isfinite(boundary[0]) and np.nanmin(boundary[thetas >= 12]) < boundary[0])
    rep.claim("B1", "case B flutter boundary falls as θ0 rises", ok,
              theta0_deg=thetas.tolist(), boundary_mps=boundary.tolist())


def fig8(rep: Report) -> None:
    """Fig. 8: case B forced at U = 20.4 m/s, θ0 = 7.8°, θs = 3°, 11 Hz (claim B2).

    Parameters
    ----------
    rep : Report
        The report the figure and its claims go into.
    """
    rec, sec, summary = forced_run(rep, "B", airspeed_mps=20.4, theta0_deg=7.8, theta_s_deg=3.0,
                                   freq_hz=11.0)
    rep.figure("fig08_case_b_forced", "Fig. 8 — case B, U = 20.4, θ0 = 7.8°, θs = 3°, 11 Hz",
               figures.forced_run(*last_phase_plane(rec), (sec.alpha_tip * DEG, sec.cl_tip),
                                  ("α at r̄ = 0.875 [deg]", "C_l [-]"), colour="tab:red"))
    alpha = rec.alpha[after_transient(rec), -1] * DEG

    def search() -> Finding:
        where, res, classes = forced_search(rep, "B", {"U": 20.4, "theta0_deg": 7.8}, None,
                                             theta_s_deg=3.0, freq_hz=11.0,
                                             initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
        found = nearest(where, [c == "chaotic" for c in classes])
        if found.index is None:
            return found
        at = rep.trajectory("B", 110.0 if not rep.quick else 40.0,
                            airspeed_mps=found.setting["U"],
                            theta0_deg=found.setting["theta0_deg"], theta_s_deg=3.0,
                            freq_hz=11.0, initial__phi_rad=0.0, initial__phi_dot_radps=0.0)
        tip = at.alpha[after_transient(at), -1] * DEG
        return with_evidence(found, **chaos_evidence(res, classes, found.index),
                             tip_alpha_range_deg=[float(tip.min()), float(tip.max())])

    rep.claim("B2", "case B, U = 20.4, θ0 = 7.8°, θs = 3°, 11 Hz: chaotic; tip α spans −5…28°",
              summary.motion == "chaotic", search=search, motion=summary.motion,
              lyapunov_per_s=summary.evidence.lyapunov_per_s,
              tip_alpha_range_deg=[float(alpha.min()), float(alpha.max())])


def check_34hz(rep: Report) -> None:
    """§4.2: the stall model's undamped frequency against the forcing's.

    The stall model's undamped frequency √r·U/(2πb), √r = √r0 + r2·ΔC_l², at the paper's α = 28° and
    U = 20.4 m/s, from the report's own configuration (its ONERA set, its airfoil and chord): a
    change of any of them can move the verdict.

    Parameters
    ----------
    rep : Report
        The report the check goes into.
    """
    model = rep.preset("B").model
    dcl = float(static_curves(math.radians(28.0), model.airfoil).dcl)
    f = ((model.onera.sqrt_r0 + model.onera.r2 * dcl**2) * 20.4
         / (2 * math.pi * model.structure.semi_chord_m))
    rep.claim("34Hz", "stall-model natural frequency at 28°, U = 20.4 m/s: 34 Hz",
              abs(f - 34.0) < 0.1, frequency_hz=f)
