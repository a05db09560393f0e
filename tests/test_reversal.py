"""Speed reversal, zero speed and start-up supervision of the sensorless drive."""

import functools

import numpy as np
import pytest

import bldcsim
from bldcsim.build import check_buildable
from bldcsim.config import ConfigError
from bldcsim.control import startup as su
from bldcsim.control import supervisor as sv
from bldcsim.control.protection import PROTECTION_STARTUP
from bldcsim.control.supervisor_design import startup_params
from bldcsim.state_layout import view

RATED = 1500.0  # rpm
BAND = 0.01  # the speed must be within 1 % of the reference ...
DEADLINE_S = 1.5  # ... at most this long after the command
TC = 20e-6


@functools.cache
def _run(controller: str, times: tuple[float, ...], speeds: tuple[float, ...],
         duration: float, extra: tuple[tuple[str, object], ...] = ()) -> bldcsim.Result:
    overrides = {"reference.kind": "table", "reference.table_time": list(times),
                 "reference.table_speed_rpm": list(speeds), "load.kind": "none",
                 "simulation.duration": duration, "control.speed_controller": controller}
    overrides.update(dict(extra))
    return bldcsim.simulate(bldcsim.load_config("paper", overrides))


def _reversal(controller: str) -> bldcsim.Result:
    return _run(controller, (0.0, 1.0, 1.0001, 4.0), (RATED, RATED, -RATED, -RATED), 3.0)


def _through_zero(controller: str) -> bldcsim.Result:
    return _run(controller, (0.0, 1.0, 1.0001, 2.0, 2.0001, 4.0),
                (RATED, RATED, 0.0, 0.0, RATED, RATED), 3.5)


def _time_to_band(frame, command_time: float, target_rpm: float) -> float:
    """Time from ``command_time`` after which the real speed stays within :data:`BAND` of
    ``target_rpm`` to the end of the run (inf if it is outside at the end)."""
    after = frame[frame.t >= command_time]
    outside = np.flatnonzero(np.abs(after.speed_rpm.to_numpy() - target_rpm)
                             > BAND * abs(target_rpm))
    if outside.size == 0:
        return 0.0
    if outside[-1] == len(after) - 1:
        return np.inf
    return float(after.t.iloc[outside[-1] + 1]) - command_time


def _entries(frame, mode: int) -> np.ndarray:
    """Times at which the recorded mode becomes ``mode``."""
    modes = frame["mode"].to_numpy()
    starts = np.flatnonzero((modes[1:] == mode) & (modes[:-1] != mode)) + 1
    return frame.t.to_numpy()[starts]


@pytest.mark.parametrize(("controller", "hand_back_s", "start_up_s", "in_band_s"), [
    ("pi", 0.070, 0.35, 0.54),
    # The MMRAS's reference model brakes at its own pace (ω_n = 12 rad/s).
    ("mmras", 0.126, 0.35, 1.01),
])
def test_reversal_reaches_the_new_speed_within_the_deadline_and_stays(
        controller, hand_back_s, start_up_s, in_band_s):
    frame = _reversal(controller).frame
    assert _time_to_band(frame, 1.0, -RATED) <= DEADLINE_S
    assert _time_to_band(frame, 1.0, -RATED) == pytest.approx(in_band_s, abs=0.006)
    # It braked, handed back to the start-up once and started again, in reverse: alignment,
    # go and hand-over in about 0.35 s.
    assert len(_entries(frame, sv.ALIGN_FIRST)) == 1
    assert 1.0 < _entries(frame, sv.ALIGN_FIRST)[0] < 1.2
    hand_back = _entries(frame, sv.ALIGN_FIRST)[0]
    assert hand_back - 1.0 == pytest.approx(hand_back_s, abs=0.6e-3)
    running = _entries(frame, sv.RUNNING)
    assert running[running > hand_back][0] - hand_back == pytest.approx(start_up_s, abs=0.006)
    assert frame["mode"].iloc[-1] == sv.RUNNING
    assert not frame.protection.any()


@pytest.mark.parametrize(("controller", "waiting_s", "coasting_rpm", "in_band_s"), [
    ("pi", 1.07, 91.0, 0.47),
    ("mmras", 1.16, 99.0, 0.61),
])
def test_zero_reference_leaves_the_legs_off_and_the_drive_starts_again(
        controller, waiting_s, coasting_rpm, in_band_s):
    frame = _through_zero(controller).frame
    assert _time_to_band(frame, 2.0, RATED) <= DEADLINE_S
    assert _time_to_band(frame, 2.0, RATED) == pytest.approx(in_band_s, abs=0.006)
    waiting = frame[frame["mode"] == sv.WAITING]
    assert waiting.t.min() < 1.2 and waiting.t.max() == pytest.approx(2.0, abs=1e-3)
    # Handed back and waiting with the legs off from 1.07 s (PI) or 1.16 s (MMRAS), the rotor
    # coasting down from 150 rpm with J/B = 2 s: at 91 or 99 rpm when the speed is asked again.
    assert waiting.t.min() == pytest.approx(waiting_s, abs=0.006)
    assert waiting.speed_rpm.iloc[0] == pytest.approx(150.0, abs=1.0)
    assert frame.speed_rpm[frame.t >= 2.0].iloc[0] == pytest.approx(coasting_rpm, abs=0.6)
    if controller == "pi":  # the alignment catches it, swinging it back first
        assert frame.speed_rpm[frame.t >= 2.0].min() == pytest.approx(-157.4, abs=0.6)
    assert (waiting.vector == 0).all()
    coasting = waiting[waiting.t > waiting.t.min() + 0.05]  # the currents have died out
    assert np.abs(coasting[["i_a", "i_b", "i_c"]].to_numpy()).max() < 1e-6
    assert (coasting.speed_rpm.diff().iloc[1:] <= 0.0).all()  # slowing down, unpowered
    assert not frame.protection.any()


def test_a_negative_step_still_starts_in_reverse(run_paper):
    result = run_paper(reference__speed_rpm=-RATED, load__kind="none",
                       simulation__duration=0.8)
    frame = result.frame
    assert result.metrics["final_speed_rpm"] == pytest.approx(-RATED, abs=3.0)
    running = frame[frame["mode"] == sv.RUNNING]
    assert np.all(running.speed_rpm.iloc[50:] < 0.0)
    assert len(_entries(frame, sv.ALIGN_FIRST)) == 0  # one start-up, begun at t = 0


def test_a_zero_reference_never_starts():
    frame = bldcsim.simulate(bldcsim.load_config(
        "paper", {"reference.speed_rpm": 0.0, "load.kind": "none",
                  "simulation.duration": 0.2})).frame
    assert (frame["mode"] == sv.WAITING).all()
    assert (frame.vector == 0).all()
    assert not frame[["i_a", "i_b", "i_c", "speed_rpm"]].to_numpy().any()


@pytest.mark.parametrize("retries", [0, 2])
def test_a_start_up_that_cannot_hand_over_trips_after_the_retries(retries):
    # 400 poles: a fixed go vector would move the rotor by 0.3°, so the go ramps its angle
    # (twice the fixed go's time to the hand-over speed in the timeout), but at the
    # ramp's electrical frequencies the inductance keeps the current, and the rotor falls
    # out of step below 60 rpm (54-56 rpm), far from the 150 rpm whose EMF the hand-over
    # waits for.
    settings = bldcsim.load_config("paper", {"motor.poles": 400, "load.kind": "none",
                                             "startup.retries": retries,
                                             "simulation.duration": 0.6})
    timeout = startup_params(settings, settings.motor).timeout_steps * TC
    assert timeout == pytest.approx(0.125, abs=0.006)
    frame = bldcsim.simulate(settings).frame
    assert frame.speed_rpm.abs().max() < 60.0  # out of step, far from the hand-over speed
    tripped = frame[frame.protection == PROTECTION_STARTUP]
    assert tripped.t.iloc[0] == pytest.approx((retries + 1) * timeout, abs=2 * TC)
    if retries == 2:
        assert tripped.t.iloc[0] == pytest.approx(0.375, abs=0.006)
        # The legs open: the currents freewheel to zero through the diodes against the link,
        # within the time it takes a pair's 2·L_s to shed the largest of them,
        # 2·L_s·I/Vdc (measured 0.16 ms of 0.20 ms: the third phase's share dies first).
        flowing = tripped.t[tripped[["i_a", "i_b", "i_c"]].abs().max(axis=1) > 0.0]
        largest = float(tripped[["i_a", "i_b", "i_c"]].abs().iloc[0].max())
        motor = settings.motor
        shed = (2.0 * (motor.inductance - motor.mutual_inductance) * largest
                / settings.inverter.dc_voltage)
        assert 0.5 * shed < flowing.iloc[-1] + TC - tripped.t.iloc[0] <= shed + TC
    assert tripped.t.iloc[-1] == frame.t.iloc[-1]  # for good
    assert (tripped["mode"] == sv.TRIPPED).all() and (tripped.vector == 0).all()
    assert len(_entries(frame, sv.ALIGN_FIRST)) == retries  # begun again after each timeout
    assert not frame[frame.t < tripped.t.iloc[0]].protection.any()
    settled = tripped[tripped.t > tripped.t.iloc[0] + 0.05]
    assert np.abs(settled[["i_a", "i_b", "i_c"]].to_numpy()).max() < 1e-6


def test_derived_timeout_is_three_alignment_and_go_times():
    settings = bldcsim.load_config("paper")
    params = startup_params(settings, settings.motor)
    align = (params.first_steps + params.second_steps) * TC
    go = settings.motor.inertia * params.handover_speed / params.go_torque + 1e-3
    assert params.timeout_steps * TC == pytest.approx(3.0 * (align + go), abs=TC)
    assert params.timeout_steps * TC == pytest.approx(1.04, abs=0.006)  # for Table 2
    assert params.retries == 2


def test_a_timeout_shorter_than_the_alignment_is_refused():
    with pytest.raises(ConfigError, match="^startup.timeout: must exceed the alignment time"):
        check_buildable(bldcsim.load_config("paper", {"startup.timeout": 0.1}))


def test_supervision_begins_the_alignment_again_then_trips():
    state = su.new_startup_state()
    ints = state.ints
    su.follow_reference(state, 1)
    for attempt in range(3):
        ints[su.Ints.MODE] = sv.GO
        for _ in range(9):
            su.supervise(state, 10, 2)
        assert ints[su.Ints.MODE] == sv.GO
        su.supervise(state, 10, 2)
        assert ints[su.Ints.MODE] == (sv.ALIGN_FIRST if attempt < 2 else sv.TRIPPED)
    assert su.protection(state) == PROTECTION_STARTUP
    su.follow_reference(state, -1)  # tripped for good: a new reference changes nothing
    assert ints[su.Ints.MODE] == sv.TRIPPED
    assert view(ints, su.Ints)["RETRIES_USED"] == 2


def test_the_start_up_follows_the_reference():
    state = su.new_startup_state()
    ints = state.ints
    su.follow_reference(state, 0)
    assert ints[su.Ints.MODE] == sv.WAITING
    su.follow_reference(state, -1)
    assert (ints[su.Ints.MODE], ints[su.Ints.DIRECTION]) == (sv.ALIGN_FIRST, -1)
    ints[su.Ints.MODE] = sv.GO
    su.follow_reference(state, 1)  # turned round: aligned again, forward
    assert (ints[su.Ints.MODE], ints[su.Ints.DIRECTION], ints[su.Ints.MODE_STEPS]) == (
        sv.ALIGN_FIRST, 1, 0)
    su.follow_reference(state, 0)
    assert ints[su.Ints.MODE] == sv.WAITING
    assert su.demanded_direction(-15.0, 15.7) == 0
    assert su.demanded_direction(-16.0, 15.7) == -1
