"""μ and μ_pp (MODEL.md §5.4): the one definition of a run's pitch amplitude.

μ = max|φ|/φ_a and μ_pp = ½(max φ − min φ)/φ_a over the last part of the run; both are
infinite for a run that diverged. Recordings, whole runs and the sweeps' streaming extremes all
end in :func:`amplitudes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.model.params import SimConfig

__all__ = ["Amplitude", "FloatArray", "amplitudes", "before_after", "reference_phi",
           "run_amplitude", "steady_window", "window_amplitude"]


FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Amplitude:
    """μ and μ_pp, scalars or one per row of a sweep."""

    mu: FloatArray
    mu_pp: FloatArray


def reference_phi(config: SimConfig | None) -> float:
    """φ_a of the model, or the default reference where there is no freeplay half-width.

    Parameters
    ----------
    config : SimConfig or None
        The model's configuration, or None (a bag without one).
    """
    if config is None:
        return DEFAULTS.reference_phi_rad
    return config.model.freeplay.phi_a_rad or DEFAULTS.reference_phi_rad


def amplitudes(
    max_abs_phi: npt.ArrayLike, min_phi: npt.ArrayLike, max_phi: npt.ArrayLike,
    phi_ref: float, diverged: npt.ArrayLike = False,
) -> Amplitude:
    """μ and μ_pp from the extremes of φ over the window (inf where ``diverged``).

    Parameters
    ----------
    max_abs_phi : array_like
        The largest absolute φ over the window [rad], one per run.
    min_phi : array_like
        The least φ over the window [rad].
    max_phi : array_like
        The largest φ over the window [rad].
    phi_ref : float
        The φ that μ is relative to [rad] (:func:`reference_phi`).
    diverged : array_like, optional
        Where a run diverged (its μ and μ_pp are inf).
    """
    div = np.asarray(diverged, dtype=bool)
    mu = np.where(div, np.inf, np.asarray(max_abs_phi, np.float64) / phi_ref)
    mu_pp = np.where(div, np.inf, 0.5 * (np.asarray(max_phi, np.float64)
                                          - np.asarray(min_phi, np.float64)) / phi_ref)
    return Amplitude(mu, mu_pp)


def steady_window(n: int, fraction: float = DEFAULTS.window_fraction) -> slice:
    """The last ``fraction`` of ``n`` samples: where amplitudes are measured.

    Parameters
    ----------
    n : int
        How many samples the run has.
    fraction : float, optional
        The share of them, at the end, that the window is.
    """
    return slice(int(n * (1.0 - fraction)), n)


def before_after(
    t: FloatArray, phi: FloatArray, phi_ref: float, t_on: float, before_s: float = 2.0,
    fraction: float = DEFAULTS.window_fraction,
) -> tuple[float, float]:
    """μ_pp before a controller switches on and in the run's steady window: its effect.

    The first is over the ``before_s`` [s] before ``t_on`` [s], the second over the run's
    last ``fraction``.

    Parameters
    ----------
    t : numpy.ndarray
        Sim time of every sample [s].
    phi : numpy.ndarray
        φ at every sample [rad].
    phi_ref : float
        The φ that μ is relative to [rad] (:func:`reference_phi`).
    t_on : float
        The sim time the controller switches on [s].
    before_s : float, optional
        How long before ``t_on`` the first μ_pp is measured over [s].
    fraction : float, optional
        The steady window: the last ``fraction`` of the samples.
    """
    before = phi[(t >= t_on - before_s) & (t < t_on)]
    window = steady_window(t.size, fraction)
    after = phi[window][t[window] >= t_on]
    return window_amplitude(before, phi_ref)[1], window_amplitude(after, phi_ref)[1]


def window_amplitude(phi: FloatArray, phi_ref: float) -> tuple[float, float]:
    """(μ, μ_pp) of the samples ``phi`` (a window already chosen).

    Parameters
    ----------
    phi : numpy.ndarray
        φ at the samples of the window [rad].
    phi_ref : float
        The φ that μ is relative to [rad] (:func:`reference_phi`).
    """
    if phi.size == 0:
        return np.inf, np.inf
    amp = amplitudes(np.max(np.abs(phi)), phi.min(), phi.max(), phi_ref)
    return float(amp.mu), float(amp.mu_pp)


def run_amplitude(
    phi: FloatArray, phi_ref: float, *, fraction: float = DEFAULTS.window_fraction
) -> tuple[float, float]:
    """(μ, μ_pp) of a sampled φ(t) over its steady window (MODEL.md §5.4).

    Parameters
    ----------
    phi : numpy.ndarray
        φ [rad] at every sample of the run.
    phi_ref : float
        The φ that μ is relative to [rad]: φ_a, the freeplay half-width (:func:`reference_phi`).
    fraction : float
        The steady window: the last ``fraction`` of the samples.

    Returns
    -------
    tuple of float
        μ = max ``|φ|`` / φ_ref and μ_pp = ½ (max φ − min φ) / φ_ref over the window.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 1001)
    >>> run_amplitude(0.002 + 0.01 * np.sin(2 * np.pi * 10 * t), 0.005)
    (2.4, 2.0)
    """
    return window_amplitude(phi[steady_window(phi.size, fraction)], phi_ref)
