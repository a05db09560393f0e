"""The zero-crossing position source against a rotor turning at a known speed.

The terminal voltages are built from what must hold for a six-step drive (Theory, "The floating
phase"): the conducting pair's terminals at the rails (the upper one chopped at a duty), the
floating one at its EMF plus the neutral's voltage, each averaged over the control period as the
measurements are; after a commutation the outgoing phase's diode clamps its terminal to a rail for a
given time. The source closes the loop itself: the pair each period is the one of its own angle's
sector, as the six-step stage drives it.
"""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_tables
from bldcsim.config import ConfigError
from bldcsim.control import floating_phase as fp
from bldcsim.control import zero_crossing as zc
from bldcsim.control.dtc import VECTOR_LEGS, sector_from_angle, switching_vector
from bldcsim.control.supervisor import RUNNING
from bldcsim.control.timer import new_timer
from bldcsim.emf_shapes import phase_shapes
from bldcsim.signals import Measurements, NoPositionReading, new_signal_array

PWM_HZ = 20e3
ZERO_CROSSING = {"control.sensorless": True, "control.position": "zero_crossing",
                 "control.commutation": "six_step", "control.pwm.frequency": PWM_HZ,
                 "control.control_period": 1.0 / PWM_HZ}
AVERAGING_POINTS = 16


def _settings(**overrides):
    return bldcsim.load_config("paper", ZERO_CROSSING | overrides)


def _source(settings):
    motor = settings.control.motor.resolve(settings.motor)
    build = (zc.build_integration if settings.control.position == "integration"
             else zc.build_zero_crossing)
    params = build(settings, motor)
    return params, zc.new_zero_crossing_state(params, new_signal_array()), \
        controller_tables(settings)


def _terminals(theta_start, omega_e, tc, legs, floating, clamp, settings):
    """Terminal voltages averaged over one period: the rotor from ``theta_start`` at
    ``omega_e``; ``clamp`` is the rail (V) the floating terminal is held at, or None."""
    ke, vdc, duty = settings.motor.ke, settings.inverter.dc_voltage, 0.5
    pole_pairs = settings.motor.poles / 2.0
    total = np.zeros(3)
    for j in range(AVERAGING_POINTS):
        theta = theta_start + omega_e * tc * (j + 0.5) / AVERAGING_POINTS
        e = ke * omega_e / pole_pairs * np.array(phase_shapes(theta, 0, math.pi / 6.0))
        v = np.array([duty * vdc if leg > 0 else 0.0 for leg in legs])
        on = [x for x in range(3) if x != floating]
        neutral = 0.5 * (v[on[0]] + v[on[1]]) - 0.5 * (e[on[0]] + e[on[1]])
        v[floating] = clamp if clamp is not None else e[floating] + neutral
        total += v
    return tuple(total / AVERAGING_POINTS)


def _on_time_sample(theta, omega_e, legs, floating, clamp, settings):
    """Terminal voltages at an instant of the on-time (the pair's terminals at the rails)."""
    ke, vdc = settings.motor.ke, settings.inverter.dc_voltage
    e = ke * omega_e / (settings.motor.poles / 2.0) * np.array(phase_shapes(theta, 0,
                                                                           math.pi / 6.0))
    v = np.array([vdc if leg > 0 else 0.0 for leg in legs])
    on = [x for x in range(3) if x != floating]
    neutral = 0.5 * (v[on[0]] + v[on[1]]) - 0.5 * (e[on[0]] + e[on[1]])
    v[floating] = clamp if clamp is not None else e[floating] + neutral
    return tuple(v)


def _run(settings, omega_e, periods, clamp_time=0.0, start_error=0.0, speed_error=0.0,
         params_change=None, speed_step=None):
    """Turn the rotor at ``omega_e`` (electrical rad/s, signed) under the source's own
    commutation; ``speed_step = (t, factor)`` multiplies the speed by ``factor`` from ``t`` on
    (a load let go of, a stall).

    Returns the commutation errors (degrees: the rotor's angle at each sector change of the
    source's angle, less that sector's start in the sense of rotation, positive late) and
    whether the source saw the sync lost.
    """
    sense = 1 if omega_e > 0.0 else -1
    params, state, tables = _source(settings)
    if params_change:
        params = params._replace(**params_change)
    tc = settings.control.control_period
    vdc = settings.inverter.dc_voltage
    signals = new_signal_array()
    theta0 = 1.2  # rad, the rotor's angle at t = 0
    legs = np.zeros(3, np.int64)
    estimate = zc.estimate(params, tables, state, 0, Measurements(
        (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), vdc, NoPositionReading(), (0.0, 0.0, 0.0)), legs,
        False, RUNNING, sense, signals, new_timer())
    zc.start(params, state, theta0 + sense * start_error, (1.0 + speed_error) * omega_e
             / params.pole_pairs)
    sector = sector_from_angle(theta0 + sense * start_error)
    commutated_at, previous_role = -1.0, 0
    errors, lost = [], False
    rotor, speed = theta0, omega_e  # the rotor's angle at the period's start, and its speed
    for k in range(1, periods):
        legs[:] = VECTOR_LEGS[switching_vector(sector, sense > 0) - 1]
        floating = int(np.flatnonzero(legs == 0)[0])
        t_start = (k - 1) * tc
        clamp = None
        if t_start < commutated_at + clamp_time:
            clamp = vdc if previous_role < 0 else 0.0
        if speed_step is not None and t_start >= speed_step[0]:
            speed = omega_e * speed_step[1]
        voltages = _terminals(rotor, speed, tc, legs, floating, clamp, settings)
        rotor += speed * tc
        samples = _on_time_sample(rotor, speed, legs, floating, clamp, settings)
        estimate = zc.estimate(params, tables, state, k, Measurements(
            (0.0, 0.0, 0.0), voltages, vdc, NoPositionReading(), samples), legs, False,
            RUNNING, sense, signals, new_timer())
        lost = lost or zc.lost(params, state)
        new_sector = sector_from_angle(estimate.theta_e)
        if new_sector != sector:
            # Entering Θk forward is crossing its start; backward, its end.
            boundary = math.radians(150.0 + 60.0 * (new_sector - 1) + (60.0 if sense < 0 else 0))
            late = sense * (rotor - boundary)
            errors.append(math.degrees((late + math.pi) % (2 * math.pi) - math.pi))
            new_legs = VECTOR_LEGS[switching_vector(new_sector, sense > 0) - 1]
            previous_role = int(legs[int(np.flatnonzero(new_legs == 0)[0])])
            sector, commutated_at = new_sector, k * tc
    return np.array(errors), lost


RATED_E = 1500.0 * math.pi / 30.0  # the paper motor's one pole pair: electrical = mechanical


def test_the_tables_follow_the_emf_shapes():
    for sector in range(1, 7):
        x = fp.FLOATING_PHASE[sector]
        middle = fp.sector_middle(sector)
        assert phase_shapes(middle, 0, math.pi / 6.0)[x] == pytest.approx(0.0, abs=1e-12)
        after = phase_shapes(middle + 0.01, 0, math.pi / 6.0)[x]
        assert math.copysign(1.0, after) == fp.CROSSING_SLOPE[sector]
        for sense in (1.0, -1.0):
            legs = VECTOR_LEGS[switching_vector(sector, sense > 0.0) - 1]
            assert legs[x] == 0
            assert fp.commanded_sector(legs, sense) == sector


@pytest.mark.parametrize("sense", [1, -1])
def test_commutates_30_degrees_after_each_crossing_at_rated_speed(sense):
    errors, lost = _run(_settings(), sense * RATED_E, 6000)
    steady = errors[3:]
    assert len(steady) > 15
    assert not lost
    rms = math.sqrt(np.mean(steady**2))
    assert rms <= 3.0  # the bound
    # Late by at most one control period's angle (0.45°): the commutation waits for an instant.
    assert np.all(steady > -0.05) and np.all(steady < math.degrees(RATED_E / PWM_HZ) + 0.05)


INTEGRATION = {"control.position": "integration"}


@pytest.mark.parametrize("sense", [1, -1])
def test_integration_commutates_30_degrees_after_each_crossing_at_rated_speed(sense):
    errors, lost = _run(_settings(**INTEGRATION), sense * RATED_E, 6000)
    steady = errors[3:]
    assert len(steady) > 15 and not lost
    assert math.sqrt(np.mean(steady**2)) <= 3.0
    assert np.all(steady > -0.05) and np.all(steady < math.degrees(RATED_E / PWM_HZ) + 0.05)


def test_integration_commutates_a_rotor_that_changes_speed_where_it_is():
    # The speed jumps by 30 % within a sector: the timed commutation, which runs on at the
    # speed of the last intervals, is late for the sectors that follow; the integral of the
    # EMF reaches its threshold where the rotor is, at the new speed too.
    step = (0.1043, 1.3)
    timed, _ = _run(_settings(), RATED_E, 4000, speed_step=step)
    integrated, lost = _run(_settings(**INTEGRATION), RATED_E, 4000, speed_step=step)
    assert not lost
    assert np.abs(timed[3:]).max() > 5.0  # 6° late, then 3° early
    # Within one control period's angle at the new speed (0.59°) throughout.
    assert np.abs(integrated[3:]).max() < math.degrees(1.3 * RATED_E / PWM_HZ)


def test_integration_refuses_an_rc_filter_and_the_on_time_sample():
    with pytest.raises(ConfigError, match="filter_time_constant"):
        _source(_settings(**INTEGRATION, **{"observer.zero_crossing.filter_time_constant":
                                            1e-4}))
    with pytest.raises(ConfigError, match="reference.*off-time"):
        _source(_settings(**INTEGRATION, **{"observer.zero_crossing.reference": "half_dc"}))


def test_the_integration_threshold_is_the_flux_of_30_degrees_of_ramp():
    # 120° flat top: the apparent EMF rises linearly over the 30° after its zero, to Ke·ω:
    # ∫ = (Ke/p)·(π/6)/2.
    params, _, _ = _source(_settings(**INTEGRATION))
    assert params.flux_threshold == pytest.approx(0.4 * math.pi / 12.0, rel=1e-9)


def test_against_half_the_link_sampled_in_the_on_time():
    settings = _settings(**{"observer.zero_crossing.reference": "half_dc"})
    for sense in (1, -1):
        errors, lost = _run(settings, sense * RATED_E, 6000)
        steady = errors[3:]
        assert len(steady) > 15 and not lost
        assert math.sqrt(np.mean(steady**2)) <= 3.0
        assert np.all(np.abs(steady) < math.degrees(RATED_E / PWM_HZ) + 0.05)


def test_an_rc_filter_lag_is_compensated():
    tau = 0.3e-3  # 2.7° electrical at rated speed
    settings = _settings(**{"observer.zero_crossing.filter_time_constant": tau})
    compensated, _ = _run(settings, RATED_E, 6000)
    params, _, _ = _source(settings)
    uncompensated, _ = _run(settings, RATED_E, 6000, params_change={"filter_lag": 0.0})
    assert math.sqrt(np.mean(compensated[3:] ** 2)) <= 3.0
    lag_deg = math.degrees(RATED_E * params.filter_lag)
    assert np.mean(uncompensated[3:]) - np.mean(compensated[3:]) == pytest.approx(lag_deg,
                                                                                   rel=0.1)


def test_a_wrong_start_is_pulled_in():
    errors, lost = _run(_settings(), RATED_E, 8000, start_error=math.radians(20.0),
                        speed_error=-0.2)
    assert not lost
    assert abs(errors[0]) > 5.0  # the first commutation is off by the wrong start
    assert np.all(np.abs(errors[6:]) < 1.0)


def test_a_clamp_longer_than_the_window_is_a_loss_of_sync():
    window_s = math.radians(30.0) / RATED_E
    short, short_lost = _run(_settings(), RATED_E, 6000, clamp_time=0.5 * window_s)
    assert not short_lost
    assert math.sqrt(np.mean(short[3:] ** 2)) <= 3.0
    _, lost = _run(_settings(), RATED_E, 6000, clamp_time=1.2 * window_s)
    assert lost


def test_the_source_needs_six_step_commutation():
    with pytest.raises(ConfigError, match=r"^control\.commutation: the zero_crossing source"):
        _source(_settings(**{"control.commutation": "dtc"}))


def test_an_advance_beyond_the_crossing_is_refused():
    with pytest.raises(ConfigError, match=r"^control\.pwm\.advance_deg: with zero-crossing"):
        _source(_settings(**{"control.pwm.advance_deg": 35.0}))
