"""The supervisor's state machine: its table, and the mode changes that runs record."""

import ast
from pathlib import Path

import numpy as np
import pytest

import bldcsim
from bldcsim.control import startup as su
from bldcsim.control import supervisor as sv
from bldcsim.control.supervisor import TABLE, TRANSITIONS, Event, Mode

CONTROL = Path(sv.__file__).parent
C_ZERO_CROSSING = Path(__file__).parents[1] / "examples" / "c" / "zero_crossing_stage.c"
ALLOWED = {(before, after) for before, _, after in TRANSITIONS}


def _changes(frame) -> set[tuple[Mode, Mode]]:
    """Every change of the recorded mode, ``(before, after)``."""
    modes = frame["mode"].to_numpy()
    at = np.flatnonzero(modes[1:] != modes[:-1])
    return {(Mode(int(modes[i])), Mode(int(modes[i + 1]))) for i in at}


# The record holds the mode each control period ran in. A drive handed back waits no period
# when its reference already demands a direction: the next period begins the start-up.
RECORDABLE = ALLOWED | {(before, after) for before, middle in ALLOWED
                        if middle == Mode.WAITING
                        for waiting, after in ALLOWED if waiting == Mode.WAITING}


def _recorded(preset: str, overrides: dict) -> tuple[Mode, set[tuple[Mode, Mode]]]:
    """The first mode and the mode changes of a run logged at every control period (two
    changes within a log period could hide a step the table does not have), each a
    transition of the table."""
    settings = bldcsim.load_config(preset, overrides)
    settings = bldcsim.load_config(preset, overrides | {
        "simulation.log_period": settings.control.control_period})
    frame = bldcsim.simulate(settings).frame
    changes = _changes(frame)
    assert changes - RECORDABLE == set()
    return Mode(int(frame["mode"].iloc[0])), changes


OWN_EVENTS = {Event.OWN_ESTIMATE_VALID, Event.OWN_ESTIMATE_LOST}
"""The events of a drive whose source starts the motor itself; the sensorless drive's are the
others."""


def _reachable(start: Mode, events: set[Event]) -> set[Mode]:
    """The modes ``start`` leads to on ``events``."""
    seen, todo = {start}, [start]
    while todo:
        mode = todo.pop()
        for before, event, after in TRANSITIONS:
            if before == mode and event in events and after not in seen:
                seen.add(after)
                todo.append(after)
    return seen


def test_the_table_is_the_transitions_and_has_one_target_per_mode_and_event():
    for before, event, after in TRANSITIONS:
        assert TABLE[before, event] == after
    assert int((TABLE >= 0).sum()) == len(TRANSITIONS)
    with pytest.raises(ValueError, match="two transitions from GO on HANDED_OVER"):
        sv._table(TRANSITIONS + ((Mode.GO, Event.HANDED_OVER, Mode.WAITING),))


def test_every_mode_is_reachable_and_a_trip_is_for_good():
    sensorless = set(Event) - OWN_EVENTS
    assert _reachable(Mode.WAITING, sensorless) == set(Mode) - {Mode.OWN_START}
    assert _reachable(Mode.OWN_START, OWN_EVENTS) == {Mode.OWN_START, Mode.RUNNING}
    assert _reachable(Mode.RUNNING, OWN_EVENTS) == {Mode.OWN_START, Mode.RUNNING}
    assert (TABLE[Mode.TRIPPED] < 0).all()
    assert {before for before, _, after in TRANSITIONS if after == Mode.RUNNING} == {
        Mode.GO, Mode.COASTING, Mode.OWN_START}


def test_an_event_the_mode_has_no_transition_for_raises():
    assert sv.next_mode(sv.GO, sv.HANDED_OVER) == sv.RUNNING
    with pytest.raises(ValueError, match="no transition"):
        sv.next_mode(sv.TRIPPED, sv.ALIGN)
    with pytest.raises(ValueError, match="no transition"):
        sv.next_mode(sv.WAITING, sv.HANDED_OVER)
    state = np.array([float(sv.COASTING)])
    sv.transition(state, 0, sv.CAUGHT)
    assert state[0] == sv.RUNNING


def test_every_event_is_raised_by_the_controller():
    """No transition in the table that the code never takes: each event is used, as
    ``sv.EVENT`` in the code (not in a comment or a docstring) of the controller's modules."""
    used = set()
    for path in CONTROL.glob("*.py"):
        if path.name == "supervisor.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id == "sv"):
                used.add(node.attr)
    assert {event.name for event in Event} <= used


def test_a_start_up_is_no_longer_supervised_once_it_has_given_up():
    """A crossing source that sees the synchronism lost on the last attempt trips the drive;
    the supervision's timeout the same period leaves the trip alone."""
    state = su.new_startup_state()
    su.follow_reference(state, 1)
    state.ints[su.Ints.MODE] = sv.GO
    state.ints[su.Ints.RETRIES_USED] = 2
    state.ints[su.Ints.ATTEMPT_STEPS] = 9
    su.retry(state, 2)
    assert state.ints[su.Ints.MODE] == sv.TRIPPED
    su.supervise(state, 10, 2)
    assert state.ints[su.Ints.MODE] == sv.TRIPPED
    assert state.ints[su.Ints.ATTEMPT_STEPS] == 9


def test_a_start_a_reversal_and_a_stop_follow_the_table():
    first, changes = _recorded("paper", {
        "reference.kind": "table", "reference.table_time": [0.0, 0.7, 0.7001, 1.2, 1.2001, 3],
        "reference.table_speed_rpm": [1500.0, 1500.0, -1500.0, -1500.0, 0.0, 0.0],
        "load.kind": "none", "simulation.duration": 1.6})
    assert first == Mode.ALIGN_FIRST  # the reference demands a direction at once
    assert changes == {(Mode.ALIGN_FIRST, Mode.ALIGN_SECOND), (Mode.ALIGN_SECOND, Mode.GO),
                       (Mode.GO, Mode.RUNNING), (Mode.RUNNING, Mode.ALIGN_FIRST),
                       (Mode.RUNNING, Mode.WAITING)}


def test_an_initial_position_detection_follows_the_table():
    # With a saturation that sees the magnet the readings find it; without, they cannot, and
    # the drive aligns instead.
    base = bldcsim.load_config("paper")
    knee = 0.5 * base.control.torque_limit / (2.0 * base.motor.ke)
    first, found = _recorded("paper", {
        "startup.method": "ipd", "simulation.duration": 0.1,
        "motor.saturation": {"kind": "magnet", "knee_current": knee, "inductance_swing": 0.1}})
    assert first == Mode.DETECTING
    assert found == {(Mode.DETECTING, Mode.GO), (Mode.GO, Mode.RUNNING)}
    first, not_found = _recorded("paper", {"startup.method": "ipd", "simulation.duration": 0.4})
    assert first == Mode.DETECTING
    assert not_found == {(Mode.DETECTING, Mode.ALIGN_FIRST), (Mode.ALIGN_FIRST, Mode.ALIGN_SECOND),
                         (Mode.ALIGN_SECOND, Mode.GO), (Mode.GO, Mode.RUNNING)}


def test_a_loss_of_synchronism_caught_then_tripped_follows_the_table():
    # The plant's L 20 % below the controller's and its identification off (as in
    # tests/test_loss_of_sync.py): lost twice at speed, caught each time, then tripped.
    _, changes = _recorded("paper", {
        "motor.inductance": 0.0104, "control.motor.inductance": 0.013,
        "observer.identify_inductance": False, "simulation.duration": 2.2})
    assert {(Mode.RUNNING, Mode.COASTING), (Mode.COASTING, Mode.RUNNING),
            (Mode.RUNNING, Mode.TRIPPED)} <= changes


def test_a_start_up_that_gives_up_follows_the_table():
    # 400 poles: the rotor falls out of step before the hand-over (tests/test_reversal.py).
    _, changes = _recorded("paper", {"motor.poles": 400, "load.kind": "none",
                                     "startup.retries": 1, "simulation.duration": 0.3})
    assert changes == {(Mode.ALIGN_FIRST, Mode.ALIGN_SECOND), (Mode.ALIGN_SECOND, Mode.GO),
                       (Mode.GO, Mode.ALIGN_FIRST), (Mode.GO, Mode.TRIPPED)}


def test_a_crossing_source_s_start_follows_the_table():
    # The second alignment step lasts until the source sees the rotor still.
    _, changes = _recorded("paper", {"control.commutation": "six_step",
                                     "control.position": "zero_crossing",
                                     "simulation.duration": 0.9})
    assert changes == {(Mode.ALIGN_FIRST, Mode.ALIGN_SECOND), (Mode.ALIGN_SECOND, Mode.GO),
                       (Mode.GO, Mode.RUNNING)}


def test_a_source_that_starts_itself_goes_from_its_own_start_to_running():
    # The zero-crossing drive in C parks, starts and senses the rotor itself.
    first, changes = _recorded("paper", {
        "control.sensorless": True, "control.position": "c", "control.commutation": "c",
        "control.c.source": str(C_ZERO_CROSSING), "control.c.parameters": [1.0],
        "control.control_period": 5e-5, "simulation.duration": 0.8})
    assert first == Mode.OWN_START
    assert changes == {(Mode.OWN_START, Mode.RUNNING)}


def test_the_esc_s_comparator_drive_runs_from_the_start():
    """Its source starts the motor from its own polling, with an estimate valid throughout."""
    frame = bldcsim.simulate(bldcsim.load_config("am32_vimdrones_1404", {
        "simulation.duration": 0.2})).frame
    assert (frame["mode"] == Mode.RUNNING).all()


def test_a_drive_on_a_sensor_runs_from_the_start():
    frame = bldcsim.simulate(bldcsim.load_config("paper", {
        "control.sensorless": False,
        "simulation.duration": 0.05})).frame
    assert (frame["mode"] == Mode.RUNNING).all()
