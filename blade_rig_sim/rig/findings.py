"""What the rig counts and warns about, as data: one table, one tally.

Every judgement the rig makes of its input (a command refused, a stale stamp, a saturated
answer, a lockstep period without one) is a :data:`FINDINGS` entry: the counter of
:class:`~blade_rig_sim.rig.diagnostics.Counters` it adds to, and the warning it logs, a
template formatted only when it is logged (at most once per :data:`WARN_EVERY_S` for each
kind; the ones in between are counted in the next line). :meth:`Tally.note` is the one way a
finding is made, so that a counter without its warning, or a warning counted twice, cannot be
written.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from blade_rig_sim.protocol import STAMPED_COMMAND_TOPIC
from blade_rig_sim.rig.diagnostics import Counters

__all__ = ["FINDINGS", "WARN_EVERY_S", "Finding", "Tally"]


#: A warning of one kind at most this often; the ones in between are counted [s of wall time].
WARN_EVERY_S = 1.0


@dataclass(frozen=True)
class Finding:
    """One kind of judgement.

    ``counter`` is the :class:`~blade_rig_sim.rig.diagnostics.Counters` field it adds one to
    (empty: it is not counted); ``warning`` the line it logs, a :meth:`str.format` template of
    the fields :meth:`Tally.note` is given (empty: it is not logged).
    """

    counter: str = ""
    warning: str = ""


_STAMP = "a pitch command stamped {stamp_s:.6f} s"
#: Every finding, by name. The names of :class:`~blade_rig_sim.rig.commands.StampRules`'
#: verdicts are findings too.
FINDINGS: Mapping[str, Finding] = MappingProxyType({
    "accepted": Finding("accepted"),
    "rejected": Finding("rejected", "rejected {what}: {why}"),
    "off_grid": Finding("rejected", "rejected " + _STAMP + ": the stamp of no state (they are "
                        "multiples of dt = {dt_ns} ns)"),
    "future": Finding("future_commands", "ignored " + _STAMP + ": the last state published is "
                      "{last_s:.6f} s"),
    "duplicate": Finding("duplicate_commands"),
    "stale": Finding("stale_commands", "ignored a stale pitch command (stamp {stamp_s:.6f} s, "
                     "the rig is at {last_s:.6f} s)"),
    "late": Finding("late_commands"),
    "unstamped": Finding("unstamped_in_lockstep", "lockstep: an unstamped pitch command cannot "
                         f"answer a state; answer on {STAMPED_COMMAND_TOPIC} with the state's "
                         "stamp"),
    "saturated": Finding("saturated", "pitch command {theta:.4g} rad beyond ±{limit:.4g} rad: "
                         "acted on at the limit"),
    "fallback": Finding("fallbacks"),
    "command_stale": Finding("", "pitch command stale for {age:.3f} s: back to the swashplate "
                             "law"),
    "lockstep_timeout": Finding("lockstep_timeouts", "lockstep: no command for {waited:.3f} s; "
                                "the swashplate law takes this period"),
    "unanswerable": Finding("unanswerable_states"),
    "parameter_refused": Finding("parameter_refusals"),
    "divergence": Finding("divergences"),
    "qos": Finding("qos_incompatible", "a peer's QoS on {topic} is incompatible with the rig's "
                   "({policy})"),
    "airspeed_held": Finding("", "U + gust = {wanted:.4g} m/s is held at {seen:.4g} m/s while "
                             "it lasts"),
})


class Tally:
    """The run's counters, and its warnings, each kind logged at most every WARN_EVERY_S.

    Parameters
    ----------
    wall : callable
        The wall clock [s].
    log : callable
        Where a warning's line goes.
    """

    def __init__(self, wall: Callable[[], float], log: Callable[[str], None]) -> None:
        self.counts = Counters()
        self._wall, self._log = wall, log
        self._last: dict[str, tuple[float, int]] = {}  # kind → (last logged, suppressed)

    def note(self, name: str, kind: str = "", **fields: object) -> None:
        """Make the finding ``name``: count it, and warn (at most once a WARN_EVERY_S a kind).

        Parameters
        ----------
        name : str
            A key of :data:`FINDINGS`.
        kind : str
            What its warnings are rate-limited by (default: ``name``); a refusal's is what was
            refused, so that one flood does not hide another.
        **fields
            The fields of its warning's template.
        """
        finding = FINDINGS[name]
        if finding.counter:
            setattr(self.counts, finding.counter, getattr(self.counts, finding.counter) + 1)
        if not finding.warning:
            return
        kind = kind or name
        now = self._wall()
        last, suppressed = self._last.get(kind, (-math.inf, 0))
        if now - last < WARN_EVERY_S:
            self._last[kind] = (last, suppressed + 1)
            return
        self._last[kind] = (now, 0)
        more = f" (and {suppressed} more like it)" if suppressed else ""
        self._log(finding.warning.format(**fields) + more)
