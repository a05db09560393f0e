"""The ESC's comparator front end and the firmware's detection on it: the front end's RC,
hysteresis and noise against their closed forms, the source's polling, blanking, filter,
timeout and desync rules on synthetic comparator readings, and the whole drive on the 1404
rig against the same drive on Hall sensors and against the ideal commutation instants."""

import math

import numpy as np
import pytest
from numba import njit

import bldcsim
from bldcsim.analysis.commutation import commutation_timing_errors
from bldcsim.build import controller_params
from bldcsim.config import ConfigError
from bldcsim.control import comparator as cmp
from bldcsim.control import floating_phase as fp
from bldcsim.control import six_step
from bldcsim.control import timer as tm
from bldcsim.control.dtc import VECTOR_LEGS, switching_vector
from bldcsim.control.timer import new_timer
from bldcsim.engine import _watch_timer
from bldcsim.model.comparator import (
    FILTERED,
    HELD_SINCE,
    LEVEL,
    front_end_interval,
    new_front_end_state,
)
from bldcsim.model.noise import SIZE as NOISE_SIZE
from bldcsim.model.noise import new_noise_state, seed_noise
from bldcsim.params import ComparatorFrontEnd
from bldcsim.signals import ComparatorReading, Measurements, new_signal_array

RIG = "am32_vimdrones_1404"
ON_COMPARATOR = {"control.position": "comparator", "control.sensorless": True}
NO_NOISE = 1e-6  # s, the noise's time constant where there is no noise


def _front(tau=0.0, hysteresis=0.0, noise=0.0, noise_tc=NO_NOISE) -> ComparatorFrontEnd:
    return ComparatorFrontEnd(tau, hysteresis, noise, noise_tc)


def test_the_divider_rc_follows_a_ramp_exactly_whatever_the_intervals():
    # y' = (u − y)/τ with u = a·t from rest: y = a·(t − τ·(1 − e^{−t/τ})).
    tau, slope, duration = 2e-6, 3e5, 7e-6
    exact = slope * (duration - tau * (1.0 - math.exp(-duration / tau)))
    for steps in (np.array([duration]), np.diff(np.r_[0.0, np.sort(
            np.random.default_rng(1).uniform(0.0, duration, 36)), duration])):
        state, t = new_front_end_state(), 0.0
        for step in steps:
            u0, u1 = slope * t, slope * (t + step)
            front_end_interval(_front(tau), state, (u0, u0, u0), (u1, u1, u1), t, step,
                               new_noise_state())
            t += step
        assert state[FILTERED, 0] == pytest.approx(exact, rel=1e-12)


def test_the_comparator_toggles_where_its_input_passes_the_hysteresis_band():
    state = new_front_end_state()
    # Up from -1 V to +1 V over 1 s: high where u = +h/2 = 0.1 V, at 0.55 s.
    front_end_interval(_front(hysteresis=0.2), state, (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0),
                       0.0, 1.0, new_noise_state())
    assert state[LEVEL, 0] == 1.0
    assert state[HELD_SINCE, 0] == pytest.approx(0.55, abs=1e-12)
    # Down again over the next second: low where u = −0.1 V, at 1.55 s; inside the band no
    # toggle at all.
    front_end_interval(_front(hysteresis=0.2), state, (1.0, 0.05, 1.0), (-1.0, -0.05, 0.0),
                       1.0, 1.0, new_noise_state())
    assert (state[LEVEL, 0], state[LEVEL, 1], state[LEVEL, 2]) == (0.0, 1.0, 1.0)
    assert state[HELD_SINCE, 0] == pytest.approx(1.55, abs=1e-12)
    assert state[HELD_SINCE, 1] == pytest.approx(0.55, abs=1e-12)


@njit
def _noise_samples(front, steps: int, step: float, seed: int) -> np.ndarray:
    noise = np.zeros(NOISE_SIZE)
    seed_noise(noise, seed)
    state = np.zeros((4, 3))
    zero = (0.0, 0.0, 0.0)
    out = np.empty(steps)
    for j in range(steps):
        front_end_interval(front, state, zero, zero, j * step, step, noise)
        out[j] = state[1, 0]
    return out


def test_the_input_noise_has_its_rms_and_its_band():
    sigma, bandwidth, step = 0.05, 20e3, 1e-6
    time_constant = 1.0 / (2.0 * math.pi * bandwidth)
    noise = _noise_samples(_front(noise=sigma, noise_tc=time_constant), 400_000, step, 3)
    assert noise.std() == pytest.approx(sigma, rel=0.03)
    lag = 4  # samples: its autocorrelation falls as e^{−lag·step/τ_n}
    correlation = np.corrcoef(noise[:-lag], noise[lag:])[0, 1]
    assert correlation == pytest.approx(math.exp(-lag * step / time_constant), abs=0.01)


# --- the source on synthetic readings -------------------------------------------------------

def _source(**changes):
    settings = bldcsim.load_config(RIG, ON_COMPARATOR)
    params = controller_params(settings).position._replace(**changes)
    signals = new_signal_array()
    return params, cmp.new_comparator_state(params, signals), signals


def _legs(sector: int) -> np.ndarray:
    return VECTOR_LEGS[switching_vector(sector, True) - 1].astype(np.int64)


def _reading(sector: int, past_zero: bool, held: float) -> Measurements:
    """The floating phase of ``sector`` at the level past its crossing (or before), held so
    long; the other comparators low for ever."""
    floating = fp.FLOATING_PHASE[sector]
    after = 1 if fp.CROSSING_SLOPE[sector] > 0 else 0
    levels = [0, 0, 0]
    ages = [1.0, 1.0, 1.0]
    levels[floating] = after if past_zero else 1 - after
    ages[floating] = held
    return Measurements((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 12.0,
                        ComparatorReading(tuple(levels), tuple(ages)), (0.0, 0.0, 0.0))


def _step(params, state, signals, k, sector, past_zero, held=0.0, timer=None):
    return cmp.estimate(params, None, state, k, _reading(sector, past_zero, held),
                        _legs(sector), False, 3, 1, signals,
                        new_timer() if timer is None else timer)


def test_polling_needs_more_than_its_count_of_reads_past_zero():
    params, state, signals = _source(polling_reads_start=3, polling_reject_reads=1)
    tc = params.control_period
    k = 1
    _step(params, state, signals, k, 1, False)  # driving sector 1, not yet past zero
    for past in (True, True, True, False, False, True, True, True):
        k += 1
        estimate = _step(params, state, signals, k, 1, past)
        # Three reads past zero are not enough; two of the old level (more than one) start
        # the count again.
        assert state.ints[cmp.Ints.CROSSED] == 0
    k += 1
    estimate = _step(params, state, signals, k, 1, True)  # the fourth in a row
    assert state.ints[cmp.Ints.CROSSED] == 1
    assert state.floats[cmp.Floats.CROSSING_TIME] == pytest.approx(k * tc)
    # Early in the start polling commutates at once: the angle is in the next sector.
    assert fp.SECTOR1_MIDDLE + 0.5 * fp.SECTOR_WIDTH < estimate.theta_e < fp.SECTOR1_MIDDLE \
        + 1.5 * fp.SECTOR_WIDTH


def _running(params, state, signals, interval: float, k0: int = 10) -> int:
    """Put the source in interrupt mode, its interval ``interval``, its last crossing at the
    instant ``k0`` in sector 1; return ``k0``."""
    tc = params.control_period
    state.ints[cmp.Ints.POLLING] = 0
    state.floats[cmp.Floats.INTERVAL] = interval
    state.floats[cmp.Floats.INTERVALS:cmp.Floats.INTERVALS + cmp.RING] = interval
    state.ints[cmp.Ints.CROSSINGS] = 50
    state.ints[cmp.Ints.SECTOR] = 1
    state.ints[cmp.Ints.CROSSED] = 1
    state.floats[cmp.Floats.CROSSING_TIME] = k0 * tc
    state.floats[cmp.Floats.TIMER_START] = k0 * tc
    return k0


def test_an_edge_within_the_blanking_is_not_a_crossing_and_one_after_it_is():
    params, state, signals = _source(blanking=0.5, filter_reads_low=0.0, filter_reads_high=0.0)
    tc = params.control_period
    interval = 10 * tc
    k = _running(params, state, signals, interval)
    # The drive commutates into sector 2; an edge 0.35 intervals after the last crossing
    # (after the commutation, within the blanking of 0.5) is not taken.
    k += 4
    _step(params, state, signals, k, 2, True, held=k * tc - (10 * tc + 0.35 * interval))
    assert state.ints[cmp.Ints.CROSSED] == 0
    # An edge at 0.9 intervals is, at its own time.
    k = 20
    held = k * tc - (10 * tc + 0.9 * interval)
    estimate = _step(params, state, signals, k, 2, True, held=held)
    assert state.ints[cmp.Ints.CROSSED] == 1
    assert state.floats[cmp.Floats.CROSSING_TIME] == pytest.approx(10 * tc + 0.9 * interval,
                                                                   rel=1e-12)
    # The angle runs from the middle at 60° per interval.
    middle = fp.SECTOR1_MIDDLE + fp.SECTOR_WIDTH
    assert estimate.theta_e == pytest.approx(middle + fp.SECTOR_WIDTH * held / interval)
    assert estimate.speed == pytest.approx(fp.SECTOR_WIDTH / interval / params.pole_pairs)


def test_the_filter_takes_an_edge_once_it_has_held_over_the_re_reads():
    params, state, signals = _source(blanking=0.0, filter_reads_low=10.0,
                                     filter_reads_high=10.0, filter_read_time=1e-6)
    tc = params.control_period
    k = _running(params, state, signals, 10 * tc)
    k += 3
    _step(params, state, signals, k, 2, True, held=5e-6)  # held 5 µs of the 10 µs
    assert state.ints[cmp.Ints.CROSSED] == 0
    k += 1
    _step(params, state, signals, k, 2, True, held=5e-6 + tc)
    assert state.ints[cmp.Ints.CROSSED] == 1
    # The crossing is the edge plus the re-reads.
    assert state.floats[cmp.Floats.CROSSING_TIME] == pytest.approx(k * tc - (5e-6 + tc) + 10e-6,
                                                                   rel=1e-12)


def test_no_crossing_within_the_timeout_forces_a_commutation():
    params, state, signals = _source()
    tc = params.control_period
    _step(params, state, signals, 0, 1, False)
    steps = math.ceil(params.timeout / tc)
    for k in range(1, steps):
        estimate = _step(params, state, signals, k, 1, False)
        assert fp.sector_middle(1) - 0.5 * fp.SECTOR_WIDTH < estimate.theta_e \
            < fp.sector_middle(1)
    estimate = _step(params, state, signals, steps + 1, 1, False)
    assert estimate.theta_e > fp.sector_middle(1) + 0.5 * fp.SECTOR_WIDTH  # the next sector
    assert state.ints[cmp.Ints.TIMEOUTS] == 1
    assert state.ints[cmp.Ints.POLLING] == 1


def test_an_interval_that_halves_within_a_turn_is_a_desync_and_a_restart():
    params, state, signals = _source()
    tc = params.control_period
    k = _running(params, state, signals, 10 * tc)
    state.floats[cmp.Floats.LAST_MEAN] = 20 * tc  # a turn ago: twice today's mean interval
    state.ints[cmp.Ints.SECTOR] = 6
    estimate = _step(params, state, signals, k + 1, 1, False)  # into sector 1: the check
    assert state.ints[cmp.Ints.DESYNCS] == 1
    assert signals[cmp.Signal.DESYNCS] == 1.0
    assert state.ints[cmp.Ints.POLLING] == 1 and state.ints[cmp.Ints.CROSSINGS] == 0
    assert math.isnan(estimate.speed)
    estimate = _step(params, state, signals, k + 2, 1, False)
    assert math.isfinite(estimate.speed)


def test_the_comparator_source_belongs_to_the_esc():
    with pytest.raises(ConfigError, match="control.commutation"):
        controller_params(bldcsim.load_config(RIG, {"control.commutation": "six_step"}))
    with pytest.raises(ConfigError, match="control.sensorless"):
        controller_params(bldcsim.load_config(RIG, {"control.sensorless": False}))
    with pytest.raises(ConfigError, match="filter_intervals"):
        bldcsim.load_config(RIG, {**ON_COMPARATOR,
                                  "control.comparator.filter_intervals": [3e-4, 1e-4]})


def test_the_return_to_polling_follows_the_end_of_polling_unless_set():
    def returns_above(overrides: dict) -> float:
        return cmp.build_comparator(bldcsim.load_config(RIG, overrides), _nominal()
                                    ).polling_from_interval

    assert returns_above({}) == pytest.approx(1.25e-3)  # AM32: 2500 ticks after 2000
    assert returns_above({"control.comparator.polling_until_interval": 2e-3}) == \
        pytest.approx(2.5e-3)
    assert returns_above({"control.comparator.polling_from_interval": 3e-3}) == 3e-3
    with pytest.raises(ConfigError, match="polling_from_interval"):
        returns_above({"control.comparator.polling_from_interval": 0.5e-3})


def _nominal():
    return bldcsim.load_config(RIG).motor


# --- the whole drive -----------------------------------------------------------------------

def test_the_rig_s_steady_speed_converges_as_the_plant_s_step_shrinks():
    # At throttle 0.1 the 1404's current swings by amperes each PWM period about a mean of a
    # few tens of mA, and an off-time lasts 0.74 L/R: the shaft must take each interval's exact
    # mean current. Measured 4424.0 rpm at the default step (the control period, 41.7 us),
    # 4438.3 at 5 us, 4439.9 at 2.5 us and 4440.8 at 1.25 us.
    def at(step):
        return _steady_rpm({**ON_COMPARATOR, "simulation.log_period": 1e-4,
                            "simulation.step": step}, 0.1)

    finest = at(1.25e-6)
    assert at(None) == pytest.approx(finest, rel=0.005)  # measured 0.38 %
    assert at(2.5e-6) == pytest.approx(finest, rel=0.0005)  # measured 0.021 %


def _steady_rpm(overrides: dict, throttle: float) -> float:
    settings = bldcsim.load_config(RIG, {
        **overrides, "throttle.time": [0.0], "throttle.value": [throttle],
        "simulation.duration": 0.45})
    frame = bldcsim.simulate(settings).frame
    return float(frame.speed_rpm[frame.t > 0.35].mean())


@pytest.mark.parametrize("throttle", [0.1, 0.3, 0.5])
def test_the_comparator_drive_runs_where_the_hall_drive_does(throttle):
    # The same plant and ESC; in steady state both commutate 30° after the EMF's crossing less
    # the advance, one from the crossing, the other from the Hall edge.
    assert _steady_rpm(ON_COMPARATOR, throttle) == pytest.approx(
        _steady_rpm({}, throttle), rel=0.01)


def test_the_comparator_drive_commutates_at_its_timer_at_20000_rpm():
    # At 20 500 rpm a sector lasts 1.7 PWM periods and the wait from the crossing to the
    # commutation 0.7: only the timer within the period makes it in time. Logged every 1 us (0.9°).
    settings = bldcsim.load_config(RIG, {
        **ON_COMPARATOR, "throttle.time": [0.0], "throttle.value": [0.5],
        "simulation.duration": 0.28, "simulation.log_period": 1e-6,
        "simulation.max_record_mb": 150.0})
    frame = bldcsim.simulate(settings).frame
    late = commutation_timing_errors(frame, settings.control.pwm.advance_deg, 0.25)
    assert frame.speed_rpm[frame.t > 0.25].min() > 19500.0
    assert late.size > 300
    assert np.sqrt(np.mean(late**2)) < 1.0
    assert frame.desyncs.iloc[-1] == frame.desyncs[frame.t > 0.2].iloc[0]  # none late on


# --- the commutation timer ------------------------------------------------------------------

def _armed(edge_from=1.0, hold=0.1, rings=False):
    timer = new_timer()
    tm.arm(timer, 1, 1, edge_from, hold, rings, False)
    timer[tm.DELAY] = 2.0
    return timer


def _front_state(level: int, since: float) -> np.ndarray:
    front = new_front_end_state()
    front[LEVEL, 1], front[HELD_SINCE, 1] = level, since
    return front


def test_the_timer_fires_on_an_edge_past_its_start_and_not_before():
    timer = _armed()
    _watch_timer(timer, _front_state(1, 0.9), 0.0, 0.95, True)  # an edge before FROM
    assert tm.due(timer) == math.inf
    _watch_timer(timer, _front_state(1, 1.5), 0.0, 1.4, False)
    assert tm.due(timer) == pytest.approx(1.5 + 0.1 + 2.0)  # edge + re-reads + delay
    assert timer[tm.EDGE_AT] == 1.5


def test_a_level_undone_within_the_re_reads_clears_the_fire():
    timer = _armed()
    _watch_timer(timer, _front_state(1, 1.5), 0.0, 1.4, False)
    _watch_timer(timer, _front_state(0, 1.55), 0.0, 1.5, False)  # back within 0.1
    assert tm.due(timer) == math.inf
    _watch_timer(timer, _front_state(1, 1.7), 0.0, 1.6, False)  # and again: fires at the new edge
    assert tm.due(timer) == pytest.approx(1.7 + 0.1 + 2.0)
    _watch_timer(timer, _front_state(0, 1.9), 0.0, 1.8, False)  # undone after the re-reads: stays
    assert tm.due(timer) == pytest.approx(3.8)


def test_a_level_held_from_before_fires_at_a_switching_only_where_the_input_rings():
    for rings, expected in ((False, math.inf), (True, 1.2 + 0.1 + 2.0)):
        timer = _armed(rings=rings)
        _watch_timer(timer, _front_state(1, 0.5), 0.0, 1.1, False)  # no switching: no edge
        assert tm.due(timer) == math.inf
        _watch_timer(timer, _front_state(1, 0.5), 0.0, 1.2, True)
        assert tm.due(timer) == pytest.approx(expected)


@pytest.mark.parametrize("share, pattern", [
    (0.1, (True, True, False, True)),  # the stage's commutation before the PWM's off edge
    (0.5, (True, False, False, True)),  # within the off-time
    (0.9, (True, False, True, True)),  # after the on edge
    (1.0, (True, False, True, True)),  # none
])
def test_the_timer_rows_follow_the_pwm_around_the_stages_own_commutation(share, pattern):
    # Duty 0.5: off at 0.25, on again at 0.75 of the period.
    mode, sector, duty = six_step.COMPLEMENTARY, 3, 0.5
    on, later = np.zeros(3, np.int64), np.zeros((3, 3), np.int64)
    six_step.pwm_period(mode, six_step.new_six_step_state(), sector, 1.0, duty, 1.0, on,
                        later)
    off = later[0].copy()
    timer = new_timer()
    six_step.pwm_rows(mode, timer, sector, 1.0, duty, share)
    for segment, is_on in enumerate(pattern):
        row = timer[tm.ROWS + 3 * segment:tm.ROWS + 3 * segment + 3].astype(np.int64)
        assert list(row) == list(on if is_on else off), segment
