"""The throttle-commanded ESC stage: its throttle-to-duty chain period by period, its settings'
checks, the rig's DC link, and the commutation at its instant on a running rig."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.analysis.commutation import commutation_timing_errors
from bldcsim.build import controller_params, plant_params
from bldcsim.config import ConfigError, Settings
from bldcsim.control import esc
from bldcsim.control.timer import new_timer
from bldcsim.model.dc_link import dc_link_step
from bldcsim.signals import HallReading, Measurements

PERIOD = 1.0 / 24e3
RIG = "am32_vimdrones_1404"
ON_HALLS = {"control.position": "sensor", "control.sensorless": False,
            "sensors.position": "hall"}  # the rig's ESC on Hall sensors instead of its comparator


def _meas(pair_current: float = 0.0) -> Measurements:
    # Phase b feeds the pair from the upper rail in sector 1 forward (V2: b up, c down).
    currents = (0.0, pair_current, -pair_current)
    return Measurements(currents, (0.0, 0.0, 0.0), 12.0, HallReading(1, 0.0),
                        (math.nan, math.nan, math.nan))


SECTOR_1 = math.radians(160.0)  # inside sector 1 (150° to 210°)


def _run(params, state, periods: int, speed=0.0, current=0.0, theta=SECTOR_1):
    """The duty of each of ``periods`` periods at a fixed angle and speed."""
    legs, later = np.zeros(3, np.int64), np.zeros((3, 3), np.int64)
    duties = []
    for _ in range(periods):
        esc.esc_step(params, state, theta, speed, _meas(current), 0.0, legs, later,
                     new_timer())
        duties.append(state.floats[esc.Floats.DUTY])
    return np.array(duties)


def _neutral(**changes) -> dict:
    settings = bldcsim.load_config(RIG).model_dump()
    esc_settings = settings["control"]["esc"]
    for key in ("slew_startup", "slew_low_speed", "slew_high_speed", "duty_cap_low_erpm",
                "duty_cap_high_erpm"):
        esc_settings[key] = None
    esc_settings |= {"min_duty": 0.0, "full_scale_throttle": 1.0, "startup_duty": 0.0,
                     "startup_duty_max": 1.0}
    settings["throttle"] = {"time": [0.0], "value": [0.4]}
    for key, value in changes.items():
        section, name = key.split("__")
        (settings["control"]["esc"] if section == "esc" else settings[section])[name] = value
    return settings


def _stage_from(raw: dict):
    settings = Settings.model_validate(raw)
    params = controller_params(settings).commutation
    return params, esc.new_esc_state(params, np.full(64, np.nan))


def test_with_neutral_settings_the_duty_is_the_throttle():
    params, state = _stage_from(_neutral())
    assert _run(params, state, 3) == pytest.approx([0.4, 0.4, 0.4])


def test_the_duty_map_runs_from_its_minimum_to_one_at_full_scale():
    for throttle, expected in ((0.01, 0.1 + 0.9 * 0.01 / 0.8), (0.4, 0.1 + 0.9 * 0.5),
                               (0.9, 1.0)):
        params, state = _stage_from(_neutral(esc__min_duty=0.1, esc__full_scale_throttle=0.8,
                                             throttle__value=[throttle]))
        assert _run(params, state, 1)[0] == pytest.approx(expected)


def test_a_zero_throttle_opens_every_leg_and_the_profile_is_followed_in_time():
    params, state = _stage_from(_neutral(throttle__time=[0.0, 10 * PERIOD, 20 * PERIOD],
                                         throttle__value=[0.3, 0.0, 0.6]))
    legs, later = np.zeros(3, np.int64), np.zeros((3, 3), np.int64)
    seen = []
    for _ in range(30):
        vector, _, _, first, second, third = esc.esc_step(
            params, state, math.radians(160.0), 0.0, _meas(), 0.0, legs, later, new_timer())
        seen.append((state.floats[esc.Floats.DUTY], vector, tuple(legs)))
    assert [s[0] for s in seen[:10]] == pytest.approx([0.3] * 10)
    assert all(s[0] == 0.0 and s[1] == 0 and s[2] == (0, 0, 0) for s in seen[10:20])
    assert [s[0] for s in seen[20:]] == pytest.approx([0.6] * 10)
    assert seen[0][1] == 2 and seen[0][2] == (0, 1, -1)  # sector 1 forward: V2, b up, c down


def test_the_start_clamp_holds_the_duty_for_its_commutations():
    params, state = _stage_from(_neutral(esc__startup_duty=0.06, esc__startup_duty_max=0.2,
                                         esc__startup_commutations=2,
                                         throttle__value=[0.5]))
    assert _run(params, state, 1)[0] == pytest.approx(0.2)
    legs, later = np.zeros(3, np.int64), np.zeros((3, 3), np.int64)
    for degrees in (220.0, 280.0):  # two sectors on: two commutations, the start is over
        esc.esc_step(params, state, math.radians(degrees), 0.0, _meas(), 0.0, legs, later,
                     new_timer())
    assert state.ints[esc.Ints.COMMUTATIONS] == 2
    assert _run(params, state, 1, theta=math.radians(280.0))[0] == pytest.approx(0.5)
    params, state = _stage_from(_neutral(esc__startup_duty=0.06, esc__startup_duty_max=0.2,
                                         throttle__value=[0.01]))
    assert _run(params, state, 1)[0] == pytest.approx(0.06)


def test_the_slew_limits_move_the_duty_at_their_rates():
    raw = _neutral(esc__slew_startup=20.0, esc__slew_low_speed=60.0, esc__slew_high_speed=150.0,
                   esc__slew_startup_commutations=0, esc__slew_startup_duty=0.05,
                   esc__slew_high_speed_from_erpm=40000.0, throttle__value=[0.9])
    params, state = _stage_from(raw)
    duty = _run(params, state, 200)
    below = duty < 0.05
    steps = np.diff(np.insert(duty, 0, 0.0))
    assert steps[below] == pytest.approx(20.0 * PERIOD)  # the start's rate below 0.05
    low = (duty > 0.06) & (duty < 0.85)
    assert steps[low] == pytest.approx(60.0 * PERIOD)
    params, state = _stage_from(raw)
    state.floats[esc.Floats.DUTY] = 0.5
    fast = 2.0 * math.pi * 50000.0 / 60.0 / 7.0  # 50 k electrical rpm, mechanical rad/s
    assert np.diff(_run(params, state, 3, speed=fast)) == pytest.approx(150.0 * PERIOD)


def test_the_low_speed_cap_rises_from_its_floor_to_one():
    raw = _neutral(esc__duty_cap_low_erpm=20000.0, esc__duty_cap_high_erpm=180000.0,
                   esc__duty_cap_min=0.2, throttle__value=[1.0])
    for erpm, cap in ((0.0, 0.2), (20000.0, 0.2), (100000.0, 0.6), (180000.0, 1.0),
                      (300000.0, 1.0)):
        params, state = _stage_from(raw)
        speed = 2.0 * math.pi * erpm / 60.0 / 7.0
        assert _run(params, state, 1, speed=speed)[0] == pytest.approx(cap)


def test_the_current_limiter_lowers_the_ceiling_in_proportion_to_the_excess():
    # At half duty a pair current of 20 A draws 10 A from the bus, 2 A over an 8 A limit: the
    # ceiling falls kp·2 A per second (above the duty, which it does not reach), at most the
    # rate; readings under the limit let it rise back to 1.
    raw = _neutral(esc__current_limit=8.0, esc__current_limit_kp=1.0, esc__current_limit_kd=0.0,
                   esc__current_limit_rate=5.0, esc__current_limit_period=1e-3,
                   throttle__value=[0.5])
    params, state = _stage_from(raw)
    steps = 24 * 20  # 20 updates of 1 ms
    assert _run(params, state, steps, current=20.0) == pytest.approx(0.5)
    assert state.floats[esc.Floats.CEILING] == pytest.approx(1.0 - 20 * 2.0 * 1e-3, rel=1e-9)
    params, state = _stage_from(raw)
    _run(params, state, steps, current=100.0)  # 42 A over: the rate's 5e-3 per update
    assert state.floats[esc.Floats.CEILING] == pytest.approx(1.0 - 20 * 5.0 * 1e-3)
    _run(params, state, steps, current=0.0)
    assert state.floats[esc.Floats.CEILING] == pytest.approx(1.0)
    params, state = _stage_from(raw)  # a ceiling below the duty's target caps the duty
    state.floats[esc.Floats.CEILING] = 0.3
    assert _run(params, state, 1, current=0.0)[0] == pytest.approx(0.3)


def test_the_limiter_filters_its_readings_and_kicks_on_their_rise():
    raw = _neutral(esc__current_limit=8.0, esc__current_limit_kp=0.0,
                   esc__current_limit_kd=0.01, esc__current_filter_samples=4,
                   esc__current_limit_rate=100.0, throttle__value=[0.5])
    params, state = _stage_from(raw)
    _run(params, state, 24, current=16.0)  # one reading of 8 A, at the limit: no change
    assert state.floats[esc.Floats.CEILING] == pytest.approx(1.0)
    _run(params, state, 24, current=24.0)  # mean of (8, 12) = 10: error 2 A, up from 0
    assert state.floats[esc.Floats.CEILING] == pytest.approx(1.0 - 0.01 * 2.0)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"control.speed_controller": "pi"}, "control.commutation: 'esc' is throttle-commanded"),
    ({**ON_HALLS, "control.commutation": "six_step"},
     "control.speed_controller: 'throttle' drives the ESC"),
    ({"control.position": "smo"}, "control.commutation: 'esc' runs on its comparator"),
    ({"control.esc.current_limit": 8.0, "control.esc.current_limit_period": 1.01e-3},
     "control.esc.current_limit_period: must be a whole number of PWM periods"),
    ({"control.esc.startup_duty": 0.3}, "control.esc.startup_duty: must be <="),
    ({"control.esc.duty_cap_high_erpm": 1000.0}, "control.esc.duty_cap_high_erpm: must be >"),
    ({"throttle.value": [0.1, 0.2, 0.3]}, "throttle.value: needs one value per throttle.time"),
    ({"throttle.value": [0.1, 1.5], "throttle.time": [0.0, 1.0]},
     "throttle.value: entry 1 must lie in [0, 1]"),
    ({"throttle.value": [0.1, 0.2], "throttle.time": [1.0, 0.5]},
     "throttle.time: must not decrease"),
    ({"inverter.supply_sinks_current": True}, "inverter.supply_sink_resistance: a supply"),
    ({"inverter.dc_capacitance": None}, "inverter.supply_sink_resistance: a supply's sink needs"),
])
def test_bad_esc_settings_are_refused_naming_the_setting(overrides, message):
    with pytest.raises(ConfigError) as error:
        settings = bldcsim.load_config(RIG, overrides)
        controller_params(settings)
    assert str(error.value).startswith(message)


def test_the_bench_supply_absorbs_through_its_sink_resistance_then_at_its_most():
    # Above its set voltage the link discharges into the supply's sink: exponentially with
    # R_sink·C while (v − V_s)/R_sink is below the sink's greatest current, linearly at
    # I_max/C beyond it.
    plant = plant_params(bldcsim.load_config(RIG))
    r_sink, i_max = 1.0 / plant.sink_conductance, plant.sink_current_max
    c, v_s = plant.dc_capacitance, plant.dc_voltage
    assert (r_sink, i_max) == pytest.approx((15.0, 0.045))  # the rig's 0.5 V and 6 V below
    v0 = v_s + 0.5  # 33 mA: within the sink's 45 mA
    v, _ = dc_link_step(v0, False, 0.0, v_s, plant, 0.01)
    assert v == pytest.approx(v_s + 0.5 * math.exp(-0.01 / (r_sink * c)), rel=1e-12)
    v0 = v_s + 6.0  # 400 mA asked, 45 mA taken
    v, _ = dc_link_step(v0, False, 0.0, v_s, plant, 0.01)
    assert v == pytest.approx(v0 - i_max * 0.01 / c, rel=1e-12)
    v, _ = dc_link_step(11.0, False, 0.0, v_s, plant, 1e-4)  # below V_s the supply feeds it
    assert v > 11.0


def test_the_esc_commutates_at_its_instant_on_the_1404_at_20000_rpm():
    # Logged every 0.5 us (0.43 electrical degrees at 20 000 rpm on 7 pole pairs): a sector
    # lasts 1.7 PWM periods, so a commutation at the next control instant would come up to
    # 36 degrees late. With the firmware's own dead time (the preset's fitted 0.92 us delays
    # every leg's turn-on 0.79 degrees at this speed).
    settings = bldcsim.load_config(RIG, {
        **ON_HALLS, "inverter.dead_time": 0.56e-6,
        "throttle.time": [0.0], "throttle.value": [0.5], "simulation.duration": 0.12,
        "simulation.initial_speed_rpm": 20500.0, "simulation.log_period": 5e-7,
        "simulation.max_record_mb": 120.0})
    frame = bldcsim.simulate(settings).frame
    late = commutation_timing_errors(frame, settings.control.pwm.advance_deg, 0.09)
    speed = frame.speed_rpm[frame.t > 0.09]
    assert speed.min() > 19500.0
    expected = 0.03 * speed.mean() / 60.0 * 7 * 6  # commutations in the window
    assert late.size == pytest.approx(expected, rel=0.02)
    assert np.sqrt(np.mean(late**2)) < 0.3  # measured 0.27°
    assert np.abs(late).max() < 0.9  # measured 0.87°
