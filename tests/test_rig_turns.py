"""Whose turn it is, on its own: lockstep periods, the hello, the timeouts, the waits."""

from __future__ import annotations

from blade_rig_sim.rig.parameters import ALL_PARAMETERS, RigSettings
from blade_rig_sim.rig.turns import HELLO_S, RECENT_PUBLISHES, Turns

MS = 1_000_000


def _settings(**values: object) -> RigSettings:
    return RigSettings.from_values({**{k: s.default for k, s in ALL_PARAMETERS.items()}, **values})


def test_lockstep_offers_its_state_until_a_first_answer_then_times_a_silent_controller_out(
        ) -> None:
    turns = Turns.of(_settings(**{"rig.lockstep": True}), now=0.0)
    turns.published_state(0, now=0.0, answerable=True)
    assert turns.awaiting and turns.next(HELLO_S / 2, timeout_s=0.5) == "wait"
    assert turns.next(HELLO_S * 1.5, timeout_s=0.5) == "hello"
    assert turns.next(HELLO_S * 2, timeout_s=0.5) == "wait"  # the hello counts as a publish
    assert turns.next(100.0, timeout_s=0.5) == "hello"  # never timed out before a first answer
    assert turns.first_answer() and not turns.first_answer() and turns.answer_deadline is None
    assert turns.answered() and turns.next(100.0, timeout_s=0.5) == "advance"
    turns.period_runs()
    turns.published_state(MS, now=100.0, answerable=True)
    assert turns.next(100.4, timeout_s=0.5) == "wait"
    assert turns.next(100.6, timeout_s=0.5) == "lockstep_timeout"


def test_a_state_no_one_could_answer_is_not_waited_for() -> None:
    turns = Turns.of(_settings(**{"rig.lockstep": True}), now=0.0)
    turns.published_state(0, now=0.0, answerable=False)  # the bench dropped its joint states
    assert turns.next(0.0, timeout_s=0.5) == "unanswerable" and not turns.awaiting
    assert turns.next(0.0, timeout_s=0.5) == "advance"


def test_free_running_waits_for_a_controller_and_a_deadline_ends_a_silent_run() -> None:
    settings = _settings(**{"rig.wait_for_controller_s": 2.0,
                            "rig.first_answer_timeout_s": 5.0})
    turns = Turns.of(settings, now=10.0)
    assert not turns.awaiting and not turns.answered()  # free-running: nothing awaited
    assert turns.controller(False, 11.0) == "" and turns.controller_deadline == 12.0
    assert turns.controller(False, 12.0) == "gave_up" and turns.controller_deadline is None
    assert turns.controller(True, 13.0) == ""  # no longer waiting
    assert not turns.overdue(15.0) and turns.overdue(15.1)
    appeared = Turns.of(settings, now=0.0)
    assert appeared.controller(True, 1.0) == "appeared" and not appeared.overdue(1e9)


def test_only_the_recent_publishes_are_remembered_for_their_latency() -> None:
    turns = Turns.of(_settings(), now=0.0)
    for k in range(RECENT_PUBLISHES + 10):
        turns.published_state(k * MS, now=k * 1e-3, answerable=True)
    assert len(turns.published) == RECENT_PUBLISHES and 9 * MS not in turns.published
    turns.published_state(None, now=99.0, answerable=False)  # a state that was not finite
    assert turns.answerable and turns.waited(99.5) == 0.5
    turns.restart()
    assert not turns.published
