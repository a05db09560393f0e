"""The ESC's stuck-rotor cut-out: the comparator source cuts the drive after too many forced
commutations, until the throttle returns to 0 (AM32's stuck-rotor protection)."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.config import ConfigError
from bldcsim.control import comparator as cmp
from bldcsim.control import floating_phase as fp
from bldcsim.control.dtc import VECTOR_LEGS, switching_vector
from bldcsim.control.timer import CUT_OUT, new_timer
from bldcsim.signals import ComparatorReading, Measurements, new_signal_array

RIG = "am32_vimdrones_1404"
NANO = "am32_vimdrones_nano_2216"
ON_COMPARATOR = {"control.position": "comparator", "control.sensorless": True}
LEGS_OPEN = 111  # the legs column: every leg's switches off


# --- the source on synthetic readings -------------------------------------------------------

def _source(throttle: float):
    """The 1404 rig's comparator source (its firmware's limits: 10 timeouts, 100 below a
    throttle of 0.05152), the throttle held from 0, the timeout shortened to 5 periods."""
    settings = bldcsim.load_config(RIG, ON_COMPARATOR)
    params = controller_params(settings).position
    params = params._replace(timeout=5 * params.control_period,
                             throttle_time=np.array([0.0]),
                             throttle_value=np.array([throttle]))
    signals = new_signal_array()
    return params, cmp.new_comparator_state(params, signals), signals, new_timer()


def _never_past_zero(sector: int) -> Measurements:
    """The floating phase of ``sector`` short of its crossing for ever (a rotor that does not
    turn)."""
    levels = [0, 0, 0]
    levels[fp.FLOATING_PHASE[sector]] = 0 if fp.CROSSING_SLOPE[sector] > 0 else 1
    return Measurements((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 12.0,
                        ComparatorReading(tuple(levels), (1.0, 1.0, 1.0)), (0.0, 0.0, 0.0))


def _legs(sector: int) -> np.ndarray:
    return VECTOR_LEGS[switching_vector(sector, True) - 1].astype(np.int64)


def _timeouts_until_cut(params, state, signals, timer, most: int, k: int = 0) -> int:
    """The stage commutating where the source says, the comparator never past zero, until the
    source cuts the drive or ``most`` timeouts have passed; the timeouts counted."""
    sector = int(state.ints[cmp.Ints.SECTOR])
    while state.ints[cmp.Ints.TIMEOUTS] < most and timer[CUT_OUT] == 0.0:
        k += 1
        cmp.estimate(params, None, state, k, _never_past_zero(sector), _legs(sector), False,
                     3, 1, signals, timer)
        if state.ints[cmp.Ints.COMMUTE_NOW] > 0:
            sector = fp.next_sector(sector, 1.0)
    return int(state.ints[cmp.Ints.TIMEOUTS])


def test_more_than_ten_timeouts_cut_the_drive():
    params, state, signals, timer = _source(0.3)
    assert _timeouts_until_cut(params, state, signals, timer, 50) == 11
    assert timer[CUT_OUT] == 1.0 and signals[cmp.Signal.CUT_OUTS] == 1.0


def test_below_its_throttle_the_cut_waits_for_more_than_a_hundred():
    params, state, signals, timer = _source(0.05)  # below 0.05152: AM32's input below 150
    assert _timeouts_until_cut(params, state, signals, timer, 500) == 101


@pytest.mark.parametrize("throttle, crossings, cleared", [
    (0.3, 1000, False), (0.3, 1001, True),  # more than 1000 crossings at any throttle
    (0.07, 101, True), (0.08, 101, False),  # more than 100 below 0.07655 (input 200)
])
def test_the_count_of_timeouts_starts_again_after_enough_crossings(throttle, crossings,
                                                                    cleared):
    params, state, signals, timer = _source(throttle)
    assert _timeouts_until_cut(params, state, signals, timer, 5) == 5
    assert state.ints[cmp.Ints.STUCK_TIMEOUTS] == 5
    state.ints[cmp.Ints.CROSSINGS] = crossings  # as if so many had passed since
    k = 1000
    state.floats[cmp.Floats.TIMER_START] = k * params.control_period  # no timeout now
    sector = int(state.ints[cmp.Ints.SECTOR])
    cmp.estimate(params, None, state, k, _never_past_zero(sector), _legs(sector), False, 3, 1,
                 signals, timer)
    assert (state.ints[cmp.Ints.STUCK_TIMEOUTS] == 0) == cleared


def test_the_cut_out_and_its_limits_are_settings():
    settings = bldcsim.load_config(RIG, ON_COMPARATOR)
    assert settings.control.comparator.stuck_timeouts == [100, 10]
    with pytest.raises(ConfigError, match="control.comparator.stuck_timeouts"):
        bldcsim.load_config(RIG, {**ON_COMPARATOR, "control.comparator.stuck_timeouts": [10]})
    with pytest.raises(ConfigError, match="control.comparator.stuck_clear_crossings"):
        bldcsim.load_config(RIG, {**ON_COMPARATOR,
                                  "control.comparator.stuck_clear_crossings": [-1, 1000]})
    # The section's default: no cut-out, whatever the timeouts.
    params, state, signals, timer = _source(0.3)
    params = params._replace(stuck_timeouts_low=-1, stuck_timeouts_high=-1)
    assert _timeouts_until_cut(params, state, signals, timer, 40) == 40
    assert timer[CUT_OUT] == 0.0


# --- the whole drive -----------------------------------------------------------------------

def test_a_locked_rotor_is_cut_out_until_the_throttle_returns_to_zero():
    # A locked rotor has no EMF: the floating terminal sits at the virtual neutral, where a real
    # comparator's offset or hysteresis decides the level it shows (without, the rounding of
    # the plant's voltages would): 10 mV of hysteresis here.
    timeout = 22.5e-3
    settings = bldcsim.load_config(RIG, {
        **ON_COMPARATOR, "load.kind": "locked", "control.comparator.hysteresis": 0.01,
        "throttle.time": [0.05, 0.5, 0.6], "throttle.value": [0.3, 0.0, 0.3],
        "simulation.duration": 1.0, "simulation.log_period": 1e-4})
    result = bldcsim.simulate(settings)
    frame = result.frame
    t = frame.t.to_numpy()
    cuts = frame.cut_outs.to_numpy()
    cut_at = t[1:][np.diff(cuts) > 0]
    assert cut_at.size == 2  # once per throttle-on
    for on, at in zip((0.05, 0.6), cut_at, strict=True):
        # More than 10 timeouts of 22.5 ms each: not before 11 of them; measured 0.333 s.
        assert on + 11 * timeout <= at < on + 0.5
    assert cut_at[1] - 0.6 == pytest.approx(cut_at[0] - 0.05, abs=2e-3)
    held = (t > cut_at[0] + 1e-4) & (t < 0.6)
    assert np.all(frame.legs.to_numpy()[held] == LEGS_OPEN)
    late = (t > 0.45) & (t < 0.5)  # the windings' current gone through the diodes
    assert np.max(np.abs(frame[["i_a", "i_b", "i_c"]].to_numpy()[late])) < 1e-6
    assert result.status == "tripped"
    assert "stuck-rotor cut-out" in result.reason and f"t = {cut_at[0]:.4g} s" in result.reason


def test_the_nano_turning_the_wrong_way_at_a_low_throttle_is_cut_out():
    # Without its dead time the Nano at a throttle of 0.05 starts backwards and stays there:
    # each timeout's forced commutation is followed by polling "crossings" that a rotor
    # turning backwards shows at once, the field turning backwards by a sector pair per
    # timeout (-122 rpm). Below an input of 150 the firmware waits for more than 100 timeouts,
    # so the cut comes some 2.4 s after the start; measured 2.466 s.
    settings = bldcsim.load_config(NANO, {
        "inverter.dead_time": 0.0, "throttle.time": [0.1], "throttle.value": [0.05],
        "simulation.duration": 3.0, "simulation.log_period": 1e-3})
    result = bldcsim.simulate(settings)
    frame = result.frame
    t = frame.t.to_numpy()
    speed = frame.speed_rpm.to_numpy()
    assert np.mean(speed[(t > 1.5) & (t < 2.0)]) < -100.0  # locked backwards
    cut_at = float(t[np.flatnonzero(frame.cut_outs.to_numpy() > 0)[0]])
    assert 0.1 + 101 * 22.5e-3 <= cut_at < 2.7
    assert abs(speed[-1]) < 0.5 * abs(np.mean(speed[(t > 1.5) & (t < 2.0)]))  # coasting down
    assert result.status == "tripped"
    mean_before = np.mean(speed[(t >= cut_at - 0.1) & (t < cut_at)])
    assert f"{mean_before:+.1f} rpm" in result.reason and not math.isnan(mean_before)


@pytest.mark.parametrize("throttle", [0.05, 0.10])
def test_every_nano_start_goes_forward_or_is_cut_out(throttle):
    # The firmware's start (a pair driven, forced on by timeouts, polling crossings commutated
    # at once) goes the way the rotor's angle at rest sends it: from 24 electrical angles the
    # Nano started backwards from 5 at 0.05 and from 1 at 0.10 (measured), forwards from the
    # rest. Each start that went backwards must be cut out by the drive itself within the run.
    backwards = 0
    for k in range(24):
        settings = bldcsim.load_config(NANO, {
            "simulation.initial_angle_deg": k * 360.0 / 7 / 24,  # 7 pole pairs
            "throttle.time": [0.1], "throttle.value": [throttle],
            "simulation.duration": 3.0, "simulation.log_period": 1e-3})
        result = bldcsim.simulate(settings)
        frame = result.frame
        speed = frame.speed_rpm.to_numpy()
        t = frame.t.to_numpy()
        if result.status == "ok":
            assert np.mean(speed[t > 2.5]) > 300.0 * throttle / 0.05, k
            continue
        backwards += 1
        assert result.status == "tripped" and "stuck-rotor cut-out" in result.reason, k
        assert np.min(speed) < -100.0 and abs(speed[-1]) < 1.0, k  # backwards, then stopped
    assert 1 <= backwards <= 8  # measured 5 (0.05) and 1 (0.10)
