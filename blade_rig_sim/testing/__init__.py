"""The HIL bench for a user's own CI: a pytest plugin that runs a controller against the rig.

Installed with the package as the pytest plugin ``blade_rig`` (a ``pytest11`` entry point):
its :func:`~blade_rig_sim.testing.plugin.blade_rig` fixture (:mod:`.plugin`) gives a
:class:`Bench` whose :meth:`~Bench.run` starts a rig on loopback, runs the user's controller
against it, records the run and returns a :class:`RunResult` (:mod:`.bench`), on a ROS domain
leased for it alone (:mod:`.domains`).
"""

from blade_rig_sim.testing.bench import Bench, RunError, RunResult, assert_suppressed

__all__ = ["Bench", "RunError", "RunResult", "assert_suppressed"]
