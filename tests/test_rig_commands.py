"""Command arbitration on its own: the stamp rules and the delay line."""

from __future__ import annotations

import pytest

from blade_rig_sim.rig.commands import DelayLine, StampRules

MS = 1_000_000


@pytest.mark.parametrize("lockstep", [False, True])
def test_a_state_is_answered_once_and_never_from_the_future_or_between_steps(
        lockstep: bool) -> None:
    rules = StampRules(MS, lockstep)
    assert rules.judge(5 * MS + 1, 8 * MS) == "off_grid"
    assert rules.judge(9 * MS, 8 * MS) == "future"
    assert rules.judge(8 * MS, 8 * MS) == "take"
    rules.taken(8 * MS)
    assert rules.judge(8 * MS, 8 * MS) == "duplicate"
    assert rules.judge(7 * MS, 9 * MS) == "stale"  # older than the last answered
    # an older state than the last published, newer than the last answer: free-running takes
    # it, lockstep answers only the state it waits for
    assert rules.judge(9 * MS, 10 * MS) == ("stale" if lockstep else "take")
    rules.restart()
    assert rules.judge(0, 0) == "take"


def test_delayed_answers_act_at_their_step_in_order() -> None:
    line = DelayLine(delay_steps=10, dt_ns=MS)
    assert line.due_step(90 * MS) == 100 and line.next_step() is None
    line.hold(100, 0.1)
    line.hold(101, 0.2)
    assert line.next_step() == 100
    assert line.release(99) == [] and line.release(100) == [0.1]
    assert line.release(200) == [0.2] and line.next_step() is None
    line.hold(300, 0.3)
    line.clear()
    assert line.release(10**9) == []
