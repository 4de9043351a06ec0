"""Figures of one run: time histories and phase planes (matplotlib, no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from blade_rig_sim.stepper import Trajectory


def run_title(traj: Trajectory) -> str:
    c = traj.config
    op = c.operating
    return (
        f"case {c.model.case}, U = {op.airspeed_mps:g} m/s, θ0 = {math.degrees(op.theta0_rad):g}°, "
        f"θs = {math.degrees(op.theta_s_rad):g}°, Ω = {op.omega_radps / (2 * math.pi):g} Hz"
    )


def plot_trajectory(traj: Trajectory, out_dir: str | Path) -> list[Path]:
    """Write ``time_history.png`` and ``phase_planes.png`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    title = run_title(traj)
    deg = 180.0 / math.pi

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True, layout="constrained")
    axes[0].plot(traj.t, traj.phi * deg, lw=0.8)
    axes[0].set_ylabel("pitch φ [deg]")
    axes[1].plot(traj.t, traj.beta * deg, lw=0.8, color="tab:orange")
    axes[1].set_ylabel("flap β [deg]")
    axes[2].plot(traj.t, traj.output("cl_section"), lw=0.8, label="C_l")
    axes[2].plot(traj.t, traj.output("cm_section"), lw=0.8, label="C_m")
    axes[2].set_ylabel("section coefficient [-]")
    axes[2].set_xlabel("time t [s]")
    axes[2].legend(loc="upper right")
    fig.suptitle(f"Time history — {title}")
    history = out / "time_history.png"
    fig.savefig(history, dpi=110)
    plt.close(fig)

    window = traj.window()
    fig, axes = plt.subplots(1, 2, figsize=(11, 5), layout="constrained")
    axes[0].plot(traj.phi[window] * deg, traj.phi_dot[window], lw=0.5)
    axes[0].set_xlabel("φ [deg]")
    axes[0].set_ylabel("φ' [rad/s]")
    axes[0].set_title("pitch")
    axes[1].plot(traj.beta[window] * deg, traj.states[window, 0], lw=0.5, color="tab:orange")
    axes[1].set_xlabel("β [deg]")
    axes[1].set_ylabel("β' [rad/s]")
    axes[1].set_title("flap")
    fig.suptitle(f"Phase planes, last 30 % — {title}")
    phase = out / "phase_planes.png"
    fig.savefig(phase, dpi=110)
    plt.close(fig)
    return [history, phase]
