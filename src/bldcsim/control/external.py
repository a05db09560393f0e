"""Parts ``"external"`` and ``"external_duty"``: a speed law or a commutation stage decided in
Python, outside the compiled loop.

``control.speed_controller = "external"`` hands the speed law's inputs at each speed-loop
instant to a Python object and takes the torque reference it returns (an action
``"torque_reference"``); ``control.commutation = "external"`` hands the commutation stage's
inputs at each control instant to it and takes one of the seven voltage vectors it returns
(``"switch_states"``): 0 opens every leg (the currents decay through the diodes), 1 … 6 are
Table I's V1 … V6 (:data:`bldcsim.control.dtc.VECTOR_CODES`); ``control.commutation =
"external_duty"`` is the six-step stage (:mod:`bldcsim.control.six_step`, its PWM settings)
with the duty taken from the object instead of its current PI (``"duty"``): a duty in
[−1, 1] per PWM period, its sign the sense the pair motors in (+ forward; −0.0 backward, off),
its magnitude the on-time's share. Everything else — the plant, the sensors, the position
source, the start-up, the protections — stays compiled; the call leaves the compiled loop for
Python (``numba.objmode``) and back, a few microseconds.

The object is attached for the time of a run (:func:`attached`, or :func:`attach` and
:func:`detach` around a run built inside :func:`building`), by :func:`bldcsim.simulate`
with ``controller=`` or by :class:`bldcsim.env.BldcEnv`; the part's record holds only the
key it is attached under, so a compiled loop serves every controller. It gives
``step(inputs) -> action`` with :class:`SpeedLawInputs` or :class:`CommutationInputs` and
``reset(info)``, called with ``{"event": "power_up"}`` before the run and, for a speed law,
``{"event": "restart", "speed_rad_s": ω}`` whenever the drive (re)starts its speed loop on a
known speed (a compiled PI empties its integrator there). A speed law may also give
``settling_time(inertia, damping, tolerance_pct) -> s`` for the verdict's allowance;
without it ``verdict.settling_time`` must be set.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Iterator
from contextvars import ContextVar
from typing import Any, NamedTuple

import numpy as np
from numba import njit, objmode

from bldcsim.config import ConfigError, MotorSettings, Settings
from bldcsim.control.dtc import VECTOR_LEGS, sector_from_angle
from bldcsim.control.motor_model import shape_kind
from bldcsim.control.parts import Part, register
from bldcsim.control.six_step import (
    COMPLEMENTARY,
    SixStepParams,
    SixStepState,
    build_six_step,
    held_pair,
    new_six_step_state,
    timed_pwm_period,
)
from bldcsim.control.torque import torque_estimate
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.inlining import INLINE

ACTIONS = {"torque_reference": ("control.speed_controller", "external"),
           "switch_states": ("control.commutation", "external"),
           "duty": ("control.commutation", "external_duty")}
"""The action kinds: the setting of the part each one replaces, and the part that does."""
VECTORS = 7  # switch_states: 0 (all legs open) and V1 … V6

_CONTROLLERS: dict[int, Any] = {}
_KEYS = itertools.count(1)
_ATTACHED: ContextVar[int | None] = ContextVar("bldcsim_external_controller", default=None)


class SpeedLawInputs(NamedTuple):
    """What the speed law knows at a speed-loop instant (SI, mechanical rad/s)."""

    speed_reference_rad_s: float
    speed_estimate_rad_s: float  # the position source's
    load_torque_estimate_nm: float  # 0 where the drive estimates none
    inertia_kg_m2: float  # the controller's (identified, or nominal)
    damping_nm_s: float
    torque_min_nm: float  # the range the commutation stage can produce
    torque_max_nm: float
    period_s: float  # the speed-loop period


class CommutationInputs(NamedTuple):
    """What the commutation stage knows at a control instant."""

    theta_e_rad: float  # the position source's electrical angle
    speed_rad_s: float  # its mechanical speed, NaN while unknown
    torque_reference_nm: float
    currents_a: tuple[float, float, float]
    terminal_voltages_v: tuple[float, float, float]  # to the negative rail, period means
    dc_voltage_v: float


def attach(controller: Any) -> int:
    """Make ``controller`` callable from the compiled loop; return its key (:func:`detach`
    releases it).

    Raises
    ------
    ConfigError
        If it lacks ``step`` or ``reset``.
    """
    for method in ("step", "reset"):
        if not callable(getattr(controller, method, None)):
            raise ConfigError(f"controller: {type(controller).__name__} has no {method}() "
                              "method (it needs step(inputs) and reset(info))")
    key = next(_KEYS)
    _CONTROLLERS[key] = controller
    return key


def detach(key: int) -> None:
    """Release the controller attached under ``key``."""
    _CONTROLLERS.pop(key, None)


@contextlib.contextmanager
def building(key: int) -> Iterator[None]:
    """The external parts built inside the block call the controller attached under ``key``."""
    token = _ATTACHED.set(key)
    try:
        yield
    finally:
        _ATTACHED.reset(token)


@contextlib.contextmanager
def attached(controller: Any) -> Iterator[int]:
    """Attach ``controller`` for the runs built and run inside the block; yield its key."""
    key = attach(controller)
    try:
        with building(key):
            yield key
    finally:
        detach(key)


def _attached_key(setting: str, part: str) -> int:
    key = _ATTACHED.get()
    if key is None:
        raise ConfigError(f"{setting}: {part!r} takes its actions from a Python controller: "
                          "pass one to bldcsim.simulate(settings, controller=...) or use "
                          "bldcsim.env.BldcEnv")
    return key


def _controller(key: int) -> Any:
    return _CONTROLLERS[int(key)]


# --- the speed law -------------------------------------------------------------------------

class ExternalLawParams(NamedTuple):
    """The key of the attached controller."""

    key: int


def build_external_law(settings: Settings, nominal: MotorSettings) -> ExternalLawParams:
    """The attached controller's key; its settling time, or ``verdict.settling_time``.

    Raises
    ------
    ConfigError
        If no controller is attached, or neither gives the verdict's settling allowance.
    """
    key = _attached_key("control.speed_controller", "external")
    if settings.verdict.settling_time is None and not callable(
            getattr(_controller(key), "settling_time", None)):
        raise ConfigError("verdict.settling_time: the external speed law states no settling "
                          "time (give the controller a settling_time(inertia, damping, "
                          "tolerance_pct) method, or set the allowance [s])")
    return ExternalLawParams(key)


def new_external_law_state(params: ExternalLawParams, signals: np.ndarray) -> np.ndarray:
    """Tell the controller the run begins; no state of its own."""
    _controller(params.key).reset({"event": "power_up"})
    return np.zeros(1)


def call_speed_law(key: int, inputs: np.ndarray) -> float:
    """The controller's torque reference (N·m) for the speed-law inputs ``inputs``."""
    torque = float(_controller(key).step(SpeedLawInputs(*(float(x) for x in inputs))))
    if not math.isfinite(torque):
        raise ValueError(f"controller: step() returned the torque reference {torque}")
    return torque


def restart_speed_law(key: int, speed: float) -> None:
    _controller(key).reset({"event": "restart", "speed_rad_s": float(speed)})


@njit(cache=True)
def external_law_step(params, state, speed_ref, speed_est, load_est, inertia, damping,
                      torque_min, torque_max, period, signals) -> float:
    """The controller's torque reference, held within ``[torque_min, torque_max]``."""
    inputs = np.array([speed_ref, speed_est, 0.0 if math.isnan(load_est) else load_est,
                       inertia, damping, torque_min, torque_max, period])
    key = params.key
    with objmode(torque="float64"):
        torque = call_speed_law(key, inputs)
    return min(max(torque, torque_min), torque_max)


@njit(cache=True)
def external_law_reset(params, state, speed, signals) -> None:
    """Tell the controller the speed loop restarts on ``speed``."""
    key = params.key
    with objmode():
        restart_speed_law(key, speed)


def external_settling_time(params: ExternalLawParams, inertia: float, damping: float,
                           tolerance_pct: float) -> float:
    """The controller's own settling time, s (``verdict.settling_time`` takes precedence)."""
    return float(_controller(params.key).settling_time(inertia, damping, tolerance_pct))


EXTERNAL_LAW = register(Part(
    kind="speed_law", name="external", params_type=ExternalLawParams,
    build=build_external_law, new_state=new_external_law_state,
    functions={"step": external_law_step, "reset": external_law_reset},
    settling_time=external_settling_time, allocates=True,
))


# --- the commutation stage -----------------------------------------------------------------

class ExternalStageParams(NamedTuple):
    """The key of the attached controller and the motor model of the torque estimate."""

    key: int
    ke: float  # nominal V·s/rad
    shape_kind: int
    half_ramp_rad: float


def build_external_stage(settings: Settings, nominal: MotorSettings) -> ExternalStageParams:
    """The attached controller's key; the torque estimate (eq. 4) from the controller's motor.

    Raises
    ------
    ConfigError
        If no controller is attached.
    """
    return ExternalStageParams(_attached_key("control.commutation", "external"), nominal.ke,
                               shape_kind(nominal), half_ramp_rad(nominal.flat_top_deg))


def new_external_stage_state(params: ExternalStageParams | ExternalDutyParams,
                             signals: np.ndarray) -> SixStepState:
    """Tell the controller the run begins; the six-step stage's state (the duty stage's
    commutation ahead of the source)."""
    _controller(params.key).reset({"event": "power_up"})
    return new_six_step_state()


def _commutation_inputs(inputs: np.ndarray) -> CommutationInputs:
    return CommutationInputs(
        float(inputs[0]), float(inputs[1]), float(inputs[2]),
        (float(inputs[3]), float(inputs[4]), float(inputs[5])),
        (float(inputs[6]), float(inputs[7]), float(inputs[8])), float(inputs[9]))


@njit(cache=True, inline=INLINE)
def _stage_inputs(theta_e, speed, torque_ref, meas) -> np.ndarray:
    i_a, i_b, i_c = meas.currents
    v_a, v_b, v_c = meas.terminal_voltages
    return np.array([theta_e, speed, torque_ref, i_a, i_b, i_c, v_a, v_b, v_c,
                     meas.dc_voltage])


def call_stage(key: int, inputs: np.ndarray) -> int:
    """The controller's voltage vector (0 … 6) for the commutation inputs ``inputs``."""
    vector = _controller(key).step(_commutation_inputs(inputs))
    if isinstance(vector, bool) or int(vector) != vector or not 0 <= vector < VECTORS:
        raise ValueError(f"controller: step() returned {vector!r}, not a voltage vector "
                         f"0 … {VECTORS - 1}")
    return int(vector)


@njit(cache=True)
def external_stage_step(params, state, theta_e, speed, meas, torque_ref, legs_out,
                        later_legs_out, timer):
    """The controller's vector, held for the whole period; ``(vector, sector, T̂e, 1, 1, 1)``
    with the torque estimated on the position source's angle (eq. 4)."""
    inputs = _stage_inputs(theta_e, speed, torque_ref, meas)
    key = params.key
    with objmode(vector="int64"):
        vector = call_stage(key, inputs)
    for x in range(3):
        legs_out[x] = 0 if vector == 0 else VECTOR_LEGS[vector - 1, x]
    torque_est = torque_estimate(theta_e, meas.currents, params.ke, params.shape_kind,
                                 params.half_ramp_rad)
    return vector, sector_from_angle(theta_e), torque_est, 1.0, 1.0, 1.0


EXTERNAL_STAGE = register(Part(
    kind="commutation", name="external", params_type=ExternalStageParams,
    build=build_external_stage, new_state=new_external_stage_state,
    functions={"step": external_stage_step}, allocates=True,
))


# --- the six-step stage's duty -------------------------------------------------------------

class ExternalDutyParams(NamedTuple):
    """The key of the attached controller and the six-step stage it sets the duty of."""

    key: int
    six_step: SixStepParams


def build_external_duty(settings: Settings, nominal: MotorSettings) -> ExternalDutyParams:
    """The attached controller's key; the six-step stage from ``[control.pwm]``.

    Raises
    ------
    ConfigError
        If no controller is attached, or the six-step stage refuses the settings.
    """
    return ExternalDutyParams(_attached_key("control.commutation", "external_duty"),
                              build_six_step(settings, nominal))


def call_duty(key: int, inputs: np.ndarray) -> float:
    """The controller's duty (in [−1, 1]) for the commutation inputs ``inputs``."""
    duty = float(_controller(key).step(_commutation_inputs(inputs)))
    if not -1.0 <= duty <= 1.0:
        raise ValueError(f"controller: step() returned the duty {duty}, not one in [-1, 1]")
    return duty


@njit(cache=True)
def external_duty_step(params, state, theta_e, speed, meas, torque_ref, legs_out,
                       later_legs_out, timer):
    """The six-step period of the controller's duty: the pair that motors in its sign's sense,
    on for its magnitude's share (centre-aligned), the commutation at its predicted instant as
    the six-step stage's; ``(vector, sector, T̂e, edge, edge, edge)``."""
    inputs = _stage_inputs(theta_e, speed, torque_ref, meas)
    key = params.key
    with objmode(duty="float64"):
        duty = call_duty(key, inputs)
    six = params.six_step
    sense = math.copysign(1.0, duty)
    vector, sector, up, down, ahead = held_pair(state, theta_e, sense, six.advance_rad)
    first, second, third = timed_pwm_period(six, state, theta_e, speed, sector, sense,
                                            abs(duty), ahead, legs_out, later_legs_out, timer)
    torque_est = torque_estimate(theta_e, meas.currents, six.ke, six.shape_kind,
                                 six.half_ramp_rad)
    return vector, sector, torque_est, first, second, third


def duty_brakes(params: ExternalDutyParams) -> bool:
    """As the six-step stage: only ``complementary`` drives a torque against the rotation."""
    return params.six_step.mode == COMPLEMENTARY


EXTERNAL_DUTY = register(Part(
    kind="commutation", name="external_duty", params_type=ExternalDutyParams,
    build=build_external_duty, new_state=new_external_stage_state,
    functions={"step": external_duty_step}, brakes=duty_brakes, allocates=True,
))
