"""What a recorded run is: μ, μ_pp, dominant frequencies and its motion class with evidence."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
import numpy.typing as npt

from blade_rig_sim.analysis.amplitude import before_after, run_amplitude, steady_window
from blade_rig_sim.analysis.classify import Classification, Clock, classify_motion
from blade_rig_sim.analysis.defaults import DEFAULTS
from blade_rig_sim.analysis.lyapunov import largest_lyapunov
from blade_rig_sim.analysis.sections import after_transient, external_section, maxima_section
from blade_rig_sim.analysis.signals import Recording

__all__ = ["FloatArray", "Summary", "classify", "dominant_frequencies", "summarize"]


FloatArray = npt.NDArray[np.float64]


def dominant_frequencies(t: FloatArray, x: FloatArray, count: int = 3) -> list[float]:
    """The ``count`` strongest spectral peaks [Hz] (Hann window).

    Parameters
    ----------
    t : numpy.ndarray
        Equally spaced sample times [s].
    x : numpy.ndarray
        The signal at them.
    count : int
        How many peaks.
    """
    if x.size < 16:
        return []
    dt = float(np.median(np.diff(t)))
    spec = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(x.size)))
    freqs = np.fft.rfftfreq(x.size, dt)
    peaks = [i for i in range(1, spec.size - 1) if spec[i - 1] < spec[i] >= spec[i + 1]]
    best = sorted(peaks, key=lambda i: spec[i], reverse=True)[:count]
    return [round(float(freqs[i]), 3) for i in best]


def _diverged(rec: Recording) -> bool:
    phi_max, beta_max = (math.pi / 2, math.pi / 4) if rec.config is None else (
        rec.config.phi_max_rad, rec.config.beta_max_rad)
    return bool(rec.diverged or not np.all(np.isfinite(rec.phi))
                or np.max(np.abs(rec.phi)) > phi_max or np.max(np.abs(rec.beta)) > beta_max)


def classify(
    rec: Recording, *, transient_s: float = DEFAULTS.transient_s, lyapunov: bool = True
) -> Classification:
    """The §7.3 class of a recorded run.

    Its external-clock section decides when it is forced, its φ-maxima section when it is
    autonomous, and λ1 re-simulated from the recorded parameters when periodicity does not
    decide (not for externally commanded runs, which the parameters cannot repeat).

    Parameters
    ----------
    rec : Recording
        The run.
    transient_s : float
        The start of the run the sections leave out [s].
    lyapunov : bool
        Whether λ1 may be computed by re-simulating the run's configuration.
    """
    phi = rec.phi[after_transient(rec, transient_s)]
    forced = rec.omega_radps > 0
    if phi.size < 2:  # nothing after the transient
        none = np.empty(0)
        return classify_motion(diverged=_diverged(rec), phi_std_rad=math.nan,
                               clock="external" if forced else "maxima", section_phi=none,
                               section_phi_dot=none)
    sec = external_section(rec, transient_s) if forced else maxima_section(rec, transient_s)
    config = rec.config
    estimate: Callable[[], float] | None = None
    if lyapunov and config is not None and not rec.commanded:
        estimate = partial(largest_lyapunov, config, transient_s=transient_s)
    clock: Clock = "external" if forced else "maxima"
    return classify_motion(
        diverged=_diverged(rec), phi_std_rad=float(np.std(phi)), clock=clock,
        section_phi=sec.phi, section_phi_dot=sec.phi_dot, lyapunov=estimate,
        note="externally commanded: the recorded parameters cannot re-simulate it"
        if rec.commanded else None)


@dataclass(frozen=True, kw_only=True)
class Summary:
    """What :func:`summarize` finds in a recorded run: amplitudes, spectra, the class."""

    source: str
    duration_s: float
    samples: int
    omega_radps: float
    mu: float | None
    mu_pp: float | None
    dominant_hz: dict[str, list[float]]
    classification: Classification
    parameters: dict[str, Any] | None
    warnings: tuple[str, ...] = ()
    segment: tuple[int, int] = (1, 1)
    parameter_changes: tuple[tuple[float, dict[str, Any]], ...] = ()
    faults: tuple[tuple[float, str, str], ...] = ()
    #: When a controller switched on [s], and μ_pp in the 2 s before it and in the steady
    #: window after it (None without a switch-on).
    switch_on_s: float | None = None
    mu_pp_before: float | None = None
    mu_pp_after: float | None = None

    @property
    def motion(self) -> str:
        """The §7.3 class: ``static``, ``periodic-m``, ``chaotic``, ``divergent``, …."""
        return self.classification.motion

    def as_dict(self) -> dict[str, Any]:
        """The ``summary.json`` layout."""
        return {
            "source": self.source, "duration_s": self.duration_s, "samples": self.samples,
            "omega_radps": self.omega_radps, "mu": self.mu, "mu_pp": self.mu_pp,
            "dominant_hz": self.dominant_hz, "class": self.motion,
            "evidence": self.classification.evidence.as_dict(), "parameters": self.parameters,
            "warnings": list(self.warnings), "segment": list(self.segment),
            "parameter_changes": [{"t_s": t, "changes": c} for t, c in self.parameter_changes],
            "faults": [{"t_s": t, "phase": phase, "kind": kind}
                       for t, phase, kind in self.faults],
            "switch_on_s": self.switch_on_s, "mu_pp_before": self.mu_pp_before,
            "mu_pp_after": self.mu_pp_after,
        }


def summarize(
    rec: Recording, *, transient_s: float = DEFAULTS.transient_s, lyapunov: bool = True,
    window_fraction: float = DEFAULTS.window_fraction, switch_on_s: float | None = None,
) -> Summary:
    """μ, μ_pp, dominant frequencies and the §7.3 class of a recorded run.

    Parameters
    ----------
    rec : Recording
        A bag's segment or a simulated run (:func:`~blade_rig_sim.analysis.signals.load_recording`).
    transient_s : float
        The start of the run left out of the sections and λ1 [s].
    lyapunov : bool
        Whether λ1 may be computed (by re-simulating the run's configuration) when the
        section does not decide the class; a bag without its configuration has none.
    window_fraction : float
        The steady window of μ and μ_pp: the last ``window_fraction`` of the run.
    switch_on_s : float, optional
        When a controller switched on [s]: μ_pp before and after it are given (default: the
        first external command's time, when it came after the run's start).

    Returns
    -------
    Summary
        Its :meth:`~Summary.as_dict` is what ``blade-rig analyze`` writes as summary.json.
    """
    n = rec.t.size
    last = steady_window(n, window_fraction)
    result = classify(rec, transient_s=transient_s, lyapunov=lyapunov)
    divergent = result.motion == "divergent"
    mu, mu_pp = run_amplitude(rec.phi, rec.phi_a, fraction=window_fraction)

    def num(x: float) -> float | None:
        return None if divergent or not math.isfinite(x) else round(x, 6)

    on = switch_on_s if switch_on_s is not None else rec.commanded_from_s
    if on is not None and not rec.t[0] < on < rec.t[-1]:
        on = None
    before, after = (before_after(rec.t, rec.phi, rec.phi_a, on, fraction=window_fraction)
                     if on is not None else (math.nan, math.nan))

    return Summary(
        source=rec.source, duration_s=float(rec.t[-1] - rec.t[0]), samples=int(n),
        omega_radps=rec.omega_radps, mu=num(mu), mu_pp=num(mu_pp),
        dominant_hz={"phi": dominant_frequencies(rec.t[last], rec.phi[last]),
                     "beta": dominant_frequencies(rec.t[last], rec.beta[last])},
        classification=result,
        parameters=dict(rec.config.values) if rec.config else None,
        warnings=(*rec.warnings, *_length_warning(rec, result, transient_s),
                  *_change_warning(rec)),
        segment=rec.segment, parameter_changes=rec.parameter_changes, faults=rec.faults,
        switch_on_s=on, mu_pp_before=num(before), mu_pp_after=num(after),
    )


def _change_warning(rec: Recording) -> list[str]:
    """Parameters changed during the run: its class and amplitude are of the last setting."""
    if not rec.parameter_changes:
        return []
    when = ", ".join(f"{t:g} s ({', '.join(c)})" for t, c in rec.parameter_changes[:5])
    more = len(rec.parameter_changes) - 5
    return [f"parameters changed during the run at {when}{f' and {more} more' if more > 0 else ''}"
            ": the figures describe the run's end; see parameter_changes"]


def _length_warning(rec: Recording, result: Classification, transient_s: float) -> list[str]:
    """Why a run is too short to classify, in seconds of the run's own forcing."""
    if result.motion != "unresolved" or result.evidence.basis is None or not (
            result.evidence.basis.startswith("too short") or rec.t[-1] - rec.t[0] <= transient_s):
        return []
    need = DEFAULTS.min_section_points
    periods = (f"{need} forcing periods ({need * 2 * math.pi / rec.omega_radps:.1f} s)"
               if rec.omega_radps > 0 else f"{need} φ maxima")
    return [f"the run is {rec.t[-1] - rec.t[0]:.1f} s long: classifying it needs the "
            f"{transient_s:g} s transient and {periods} after it; 'unresolved'"]
