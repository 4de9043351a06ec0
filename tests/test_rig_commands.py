"""Command arbitration on its own: the stamp rules, the delay line and the judge."""

from __future__ import annotations

import math

import pytest

from blade_rig_sim.rig.commands import DelayLine, Judge, StampRules, stamped_from_cdr
from blade_rig_sim.rig.findings import Tally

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


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _judge(*, lockstep: bool = False, delay_steps: int = 0) -> tuple[Judge, list[str]]:
    logged: list[str] = []
    return Judge(Tally(_Clock(), logged.append), dt_ns=MS, lockstep=lockstep, limit_rad=0.3,
                 delay_steps=delay_steps), logged


def test_the_judge_counts_and_warns_each_refusal_once_per_kind_and_takes_the_rest() -> None:
    judge, logged = _judge()
    assert judge.swashplate([0.1, 0.0]) is None and judge.swashplate([0.1, 0.0, 1.0]) is not None
    assert judge.position(math.nan) is None and judge.position(0.1) == 0.1
    assert judge.position(7.0) == 0.3 and judge.position(-7.0) == -0.3  # at the servo's stop
    counts = judge.tally.counts
    assert (counts.rejected, counts.saturated) == (2, 2)
    # two kinds of refusal, each logged; the second saturation within a second is not
    assert logged[0].startswith("rejected swashplate command: expected 3 values")
    assert logged[1] == "rejected pitch command: θ_cmd must be a finite number [rad]"
    assert logged[2] == "pitch command 7 rad beyond ±0.3 rad: acted on at the limit"
    assert len(logged) == 3


def test_the_judges_verdicts_on_stamps_are_findings() -> None:
    judge, logged = _judge(lockstep=True)
    assert judge.unstamped(0.1) is None and judge.tally.counts.unstamped_in_lockstep == 1
    assert not judge.answers(5 * MS, 4 * MS) and judge.tally.counts.future_commands == 1
    assert "the last state published is 0.004000 s" in logged[-1]
    assert judge.answers(4 * MS, 4 * MS) and not judge.answers(4 * MS, 4 * MS)
    assert judge.tally.counts.duplicate_commands == 1
    assert not judge.answers(4 * MS + 3, 4 * MS) and judge.tally.counts.rejected == 1
    assert "the stamp of no state" in logged[-1]


def test_a_delayed_answer_is_held_until_its_step_and_a_late_one_acts_at_once() -> None:
    judge, _ = _judge(delay_steps=5)
    assert not judge.acts_now(0.1, 10 * MS, step=12)  # due at 15
    assert judge.delay.release(15) == [0.1]
    assert judge.acts_now(0.2, 10 * MS, step=20) and judge.tally.counts.late_commands == 1


def test_a_refused_stamped_command_on_the_wire_is_one_counted_line() -> None:
    judge, logged = _judge()
    assert judge.decoded(stamped_from_cdr, b"\x00" * 5000) is None
    assert judge.tally.counts.rejected == 1
    assert logged == ["rejected stamped pitch command: 5000 bytes, more than the 4096 a command "
                      "may have"]
