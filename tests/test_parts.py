"""Parts added from outside the package, by the route the README documents, and the registry.

The speed law and the position source below live in this file: registering them is all it
takes for a scenario to choose them (``control.speed_controller``, ``control.position``).
"""

import math
from typing import NamedTuple

import numpy as np
import pytest
from numba import njit

import bldcsim
from bldcsim.build import controller_params
from bldcsim.config import ConfigError
from bldcsim.control.parts import Part, PositionEstimate, names, register

# --- a proportional speed law -------------------------------------------------------------


class ProportionalParams(NamedTuple):
    gain: float  # N·m·s/rad


@njit
def proportional_step(params, state, speed_ref, speed_est, load_est, inertia, damping,
                      torque_limit, period, signals):
    return min(max(params.gain * (speed_ref - speed_est), -torque_limit), torque_limit)


@njit
def proportional_reset(params, state, speed, signals):
    pass


PROPORTIONAL_GAIN = 0.5

register(Part(
    kind="speed_law", name="proportional", params_type=ProportionalParams,
    build=lambda settings, motor: ProportionalParams(PROPORTIONAL_GAIN),
    new_state=lambda params, signals: np.zeros(1),
    functions={"step": proportional_step, "reset": proportional_reset},
))

# --- a position source: the encoder read with an angle offset -----------------------------


class OffsetEncoderParams(NamedTuple):
    pole_pairs: float
    offset_e: float  # electrical rad added to the encoder's angle
    control_period: float  # s


@njit
def offset_encoder_estimate(params, tables, state, k, meas, last_legs, aligning, mode,
                            direction, signals):
    theta_e = params.pole_pairs * meas.encoder_angle_m + params.offset_e
    previous, state[0] = state[0], meas.encoder_angle_m
    speed = math.nan
    if not math.isnan(previous):
        step = (meas.encoder_angle_m - previous + math.pi) % (2.0 * math.pi) - math.pi
        speed = step / params.control_period
    return PositionEstimate(theta_e, speed, 1.0, not math.isnan(speed), math.nan, math.nan,
                            math.nan, math.nan)


OFFSET_E = math.radians(5.0)

register(Part(
    kind="position", name="offset_encoder", params_type=OffsetEncoderParams,
    build=lambda settings, motor: OffsetEncoderParams(
        motor.poles / 2.0, OFFSET_E, settings.control.control_period),
    new_state=lambda params, signals: np.full(1, math.nan),
    functions={"estimate": offset_encoder_estimate},
))

OVERRIDES = {"control.sensorless": False, "sensors.position": "encoder",
             "control.position": "offset_encoder", "control.speed_controller": "proportional",
             "load.kind": "constant", "load.torque": 2.0, "simulation.duration": 0.3,
             "verdict.settling_time": 0.1}


@pytest.fixture(scope="module")
def toy_run():
    return bldcsim.simulate(bldcsim.load_config("paper", OVERRIDES))


def test_the_toy_parts_are_registered_beside_the_shipped_ones():
    assert {"pi", "mmras", "proportional"} <= set(names("speed_law"))
    assert {"sensor", "smo", "offset_encoder"} <= set(names("position"))
    params = controller_params(bldcsim.load_config("paper", OVERRIDES))
    assert params.speed_law == ProportionalParams(PROPORTIONAL_GAIN)
    assert params.position.offset_e == OFFSET_E


def test_the_drive_commutates_on_the_toy_sources_angle(toy_run):
    frame = toy_run.frame
    error = (frame.theta_e_est - frame.theta_e + math.pi) % (2.0 * math.pi) - math.pi
    running = frame.t > 0.01
    assert np.allclose(error[running], OFFSET_E, atol=1e-9)


def test_the_toy_law_sets_the_torque_reference(toy_run):
    # At each speed-loop instant (every 1 ms) the reference is the law's, from that instant's
    # speed estimate.
    frame = toy_run.frame
    milliseconds = frame.t.to_numpy() * 1e3
    instants = (np.abs(milliseconds - np.round(milliseconds)) < 1e-6) & (milliseconds > 2.0)
    error_rad_s = (frame.speed_ref_rpm - frame.speed_est_rpm)[instants] * math.pi / 30.0
    limit = toy_run.settings.control.torque_limit
    expected = np.clip(PROPORTIONAL_GAIN * error_rad_s, -limit, limit)
    assert instants.sum() == 297  # 3 … 299 ms
    assert np.allclose(frame.torque_ref[instants], expected, rtol=1e-12, atol=1e-12)


def test_the_toy_law_droops_as_its_gain_says_and_the_verdict_sees_it(toy_run):
    # P-only at steady state: gain·(ω* − ω) = T_L + B·ω, so ω = (gain·ω* − T_L)/(gain + B):
    # 44 rpm below the reference, which an integrator would remove (the hysteresis band and
    # the 5° offset move the mean torque by a few hundredths of a N·m, a rpm or so).
    settings = toy_run.settings
    reference_rad_s = settings.reference.speed_rpm * math.pi / 30.0
    expected_rad_s = ((PROPORTIONAL_GAIN * reference_rad_s - settings.load.torque)
                      / (PROPORTIONAL_GAIN + settings.motor.damping))
    final = toy_run.metrics["final_speed_rpm"]
    assert final == pytest.approx(expected_rad_s * 30.0 / math.pi, abs=3.0)
    assert toy_run.status == "not_tracking"  # 3 % off: outside the 1 % band


def test_a_law_without_a_settling_time_needs_the_verdicts():
    overrides = {k: v for k, v in OVERRIDES.items() if k != "verdict.settling_time"}
    with pytest.raises(ConfigError, match=r"^verdict\.settling_time: .*'proportional'"):
        controller_params(bldcsim.load_config("paper", overrides))


def test_unknown_part_names_are_refused_naming_the_setting():
    with pytest.raises(ConfigError, match=r"^control\.commutation: unknown commutation 'x' "
                                          r"\(known: dtc\)"):
        controller_params(bldcsim.load_config("paper", {"control.commutation": "x"}))
    with pytest.raises(ConfigError, match=r"^control\.position: 'smo' is a sensorless source"):
        controller_params(bldcsim.load_config("paper", {"control.sensorless": False,
                                                        "control.position": "smo"}))


def test_registering_an_incomplete_or_clashing_part_is_refused():
    with pytest.raises(ValueError, match="lacks reset"):
        register(Part("speed_law", "half", ProportionalParams, lambda s, m: None,
                      lambda p, s: None, {"step": proportional_step}))
    with pytest.raises(ValueError, match="already registered"):
        register(Part("speed_law", "pi", ProportionalParams, lambda s, m: None,
                      lambda p, s: None, {"step": proportional_step,
                                          "reset": proportional_reset}))
