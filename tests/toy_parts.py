"""Parts defined outside the package, as a user's own module would define them.

Imported, it registers a proportional speed law, a position source (the encoder read with an
angle offset) and a commutation stage that modulates within the period, each with settings of
its own (``[control.proportional]``, ``[control.offset_encoder]``, ``[control.fixed_duty]``);
``tests/test_parts.py`` runs scenarios that choose them in a process of its own through
:func:`main`, which saves the result.
"""

import json
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit
from pydantic import BaseModel, ConfigDict, Field

import bldcsim
from bldcsim.control.parts import Part, PositionEstimate, register


class _Settings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)


# --- a proportional speed law -------------------------------------------------------------


class ProportionalParams(NamedTuple):
    gain: float  # N·m·s/rad


@njit
def proportional_step(params, state, speed_ref, speed_est, load_est, inertia, damping,
                      torque_min, torque_max, period, signals):
    return min(max(params.gain * (speed_ref - speed_est), torque_min), torque_max)


@njit
def proportional_reset(params, state, speed, signals):
    pass


PROPORTIONAL_GAIN = 0.5


class ProportionalSettings(_Settings):
    gain: float = Field(PROPORTIONAL_GAIN, gt=0, description="torque per speed error [N·m·s/rad]")


PROPORTIONAL = register(Part(
    kind="speed_law", name="proportional", params_type=ProportionalParams,
    build=lambda settings, motor: ProportionalParams(PROPORTIONAL.settings_in(settings).gain),
    new_state=lambda params, signals: np.zeros(1),
    functions={"step": proportional_step, "reset": proportional_reset},
    settings=ProportionalSettings,
))

# --- a position source: the encoder read with an angle offset -----------------------------


class OffsetEncoderParams(NamedTuple):
    pole_pairs: float
    offset_e: float  # electrical rad added to the encoder's angle
    control_period: float  # s


@njit
def offset_encoder_estimate(params, tables, state, k, meas, last_legs, aligning, mode,
                            direction, signals, timer):
    angle_m = meas.position.angle_m  # an EncoderReading: the scenario has an encoder
    theta_e = params.pole_pairs * angle_m + params.offset_e
    previous, state[0] = state[0], angle_m
    speed = math.nan
    if not math.isnan(previous):
        step = (angle_m - previous + math.pi) % (2.0 * math.pi) - math.pi
        speed = step / params.control_period
    return PositionEstimate(theta_e, speed, 1.0, not math.isnan(speed), math.nan, math.nan,
                            math.nan, math.nan)


OFFSET_DEG = 5.0


class OffsetEncoderSettings(_Settings):
    offset_deg: float = Field(OFFSET_DEG, ge=-180.0, le=180.0,
                              description="electrical angle added to the encoder's [deg]")


OFFSET_ENCODER = register(Part(
    kind="position", name="offset_encoder", params_type=OffsetEncoderParams,
    build=lambda settings, motor: OffsetEncoderParams(
        motor.poles / 2.0, math.radians(OFFSET_ENCODER.settings_in(settings).offset_deg),
        settings.control.control_period),
    new_state=lambda params, signals: np.full(1, math.nan),
    functions={"estimate": offset_encoder_estimate},
    settings=OffsetEncoderSettings,
))


# --- a commutation stage that modulates within the period ---------------------------------


class FixedDutyParams(NamedTuple):
    duty: float  # share of the control period the vector is on


@njit
def fixed_duty_step(params, state, theta_e, speed, meas, torque_ref, legs_out,
                    later_legs_out, timer):
    # Centre-aligned: every leg off, V1 (a upper, c lower) for the duty about the middle, off.
    for x in range(3):
        legs_out[x] = 0
        later_legs_out[1, x] = 0
    later_legs_out[0, 0], later_legs_out[0, 1], later_legs_out[0, 2] = 1, 0, -1
    return 1, 1, 0.0, 0.5 - 0.5 * params.duty, 0.5 + 0.5 * params.duty, 1.0


DUTY = 0.3


class FixedDutySettings(_Settings):
    duty: float = Field(DUTY, ge=0.0, le=1.0, description="share of the period V1 is on [-]")


FIXED_DUTY = register(Part(
    kind="commutation", name="fixed_duty", params_type=FixedDutyParams,
    build=lambda settings, motor: FixedDutyParams(FIXED_DUTY.settings_in(settings).duty),
    new_state=lambda params, signals: np.zeros(1),
    functions={"step": fixed_duty_step},
    settings=FixedDutySettings,
))


def main(overrides_json: str, out: str, scenario: str = "paper") -> None:
    settings = bldcsim.load_config(scenario, json.loads(overrides_json))
    result = bldcsim.simulate(settings)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    result.frame.to_parquet(folder / "frame.parquet")
    summary = {"status": result.status, "reason": result.reason,
               "final_speed_rpm": result.metrics["final_speed_rpm"]}
    (folder / "summary.json").write_text(json.dumps(summary))
