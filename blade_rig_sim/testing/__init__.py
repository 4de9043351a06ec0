"""The HIL bench for a user's own CI: a pytest plugin that runs a controller against the rig.

Installed with the package as the pytest plugin ``blade_rig`` (a ``pytest11`` entry point):
its :func:`~blade_rig_sim.testing.plugin.blade_rig` fixture (:mod:`.plugin`) gives a
:class:`Bench` whose :meth:`~Bench.run` starts a rig on loopback, runs the user's controller
against it, records the run and returns a :class:`RunResult` (:mod:`.bench`), on a ROS domain
leased for it alone (:mod:`.domains`). A run's script (:func:`at`, :func:`on_event`,
:func:`when`: :mod:`blade_rig_sim.rig.script`) changes it as it goes; what its bag says happened
is read by :mod:`.reactions`.
"""

from blade_rig_sim.rig.script import at, on_event, when
from blade_rig_sim.testing.bench import Bench, RunError, RunResult, assert_suppressed
from blade_rig_sim.testing.reactions import assert_reacted, events_of, reaction_s

__all__ = ["Bench", "RunError", "RunResult", "assert_reacted", "assert_suppressed", "at",
           "events_of", "on_event", "reaction_s", "when"]
