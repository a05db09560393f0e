"""Position source ``"smo"``: the sliding-mode EMF observer, the EMF angle and the speed observer.

The sensorless source of the paper (Theory, "The paper's drive"). At each control instant the
observer (:mod:`bldcsim.control.smo`) estimates the back-EMF vector ê_αβ from the measured currents
and voltages; its angle, through the inverse table of the EMF shape
(:mod:`bldcsim.control.emf_position`), and the observer's lag give the rotor angle; after the
commutation the angle-driven speed and load observer (:mod:`bldcsim.control.speed_observer`) takes
the torque estimate and the new angle. At standstill there is no EMF: the drive's start-up runs the
motor up to where this source can take over.

The design rules (derived gains, the discrete stability limits) are :func:`build_smo`'s.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import ConfigError, MotorSettings, Settings
from bldcsim.control import emf_position as ep
from bldcsim.control import smo
from bldcsim.control import speed_observer as so
from bldcsim.control.motor_model import inductance_s, rated_emf, shape_kind
from bldcsim.control.parts import Part, PositionEstimate, register
from bldcsim.control.supervisor import RUNNING
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.inlining import INLINE
from bldcsim.signals import Signal, clarke

DEFAULT_BANDWIDTH_TC = 0.2  # ω_o·Tc: k1·Tc/Φ = 2ζ·ω_o·Tc = 0.4 < 1 (discrete limit)
OVERSPEED = 1.2  # the observer's reaching condition holds up to this share of rated speed
K1_LIMIT = 1.0  # k1·Tc/Φ below this (discrete stability of the boundary layer)


class SMOParams(NamedTuple):
    """Sliding-mode observer, EMF position and speed, speed/load observer (Theory, "The paper's
    drive")."""

    resistance: float  # Ω, nominal
    inductance_s: float  # H, nominal L − M
    k1: float  # A/s
    k3: float  # V/s, negative
    boundary_layer: float  # A
    voltage_from_switches: bool  # rebuild v_αβ from the switch states instead of measuring
    lag_time: float  # s, observer lag 2ζ/ω_o compensated in the angle
    speed_pole: float  # rad/s, p_o
    speed_weight: float  # the paper's K
    identify_inductance: bool  # identify L̂_s during the alignment (control.smo)
    pole_pairs: float
    ke: float  # nominal V·s/rad
    shape_kind: int
    half_ramp_rad: float
    control_period: float  # s, Tc


class SMOState(NamedTuple):
    """The source's state arrays, one per component."""

    smo: np.ndarray  # bldcsim.control.smo
    emf_position: ep.EmfPositionState
    speed_observer: np.ndarray  # bldcsim.control.speed_observer


def build_smo(settings: Settings, nominal: MotorSettings) -> SMOParams:
    """SMO gains (given, or derived from the motor and Tc), load observer (Theory, "The
    sliding-mode observer").

    Raises
    ------
    ConfigError
        If the gains break a discrete stability limit (:func:`check_discrete_limits`).
    """
    o, tc = settings.observer, settings.control.control_period
    l_s = inductance_s(nominal)
    bandwidth = o.bandwidth or DEFAULT_BANDWIDTH_TC / tc
    boundary = o.boundary_layer or smo.default_boundary_layer(
        settings.inverter.dc_voltage, tc, l_s, OVERSPEED * rated_emf(nominal), bandwidth,
        o.damping)
    if o.k1 is not None and o.k3 is not None:
        k1, k3 = o.k1, o.k3
        gain_name = "observer.k1"
    else:
        k1, k3 = smo.observer_gains(bandwidth, o.damping, boundary, l_s)
        gain_name = "observer.bandwidth"
    problem = discrete_limit_violation(k1, k3, boundary, l_s, tc)
    if problem:
        raise ConfigError(f"{gain_name}: {problem}")
    return SMOParams(
        resistance=nominal.resistance,
        inductance_s=l_s,
        k1=k1,
        k3=k3,
        boundary_layer=boundary,
        voltage_from_switches=o.voltage_source == "switch_states",
        lag_time=k1 * l_s / abs(k3),
        speed_pole=o.speed_pole,
        speed_weight=o.speed_weight,
        identify_inductance=o.identify_inductance,
        pole_pairs=nominal.poles / 2.0,
        ke=nominal.ke,
        shape_kind=shape_kind(nominal),
        half_ramp_rad=half_ramp_rad(nominal.flat_top_deg),
        control_period=tc,
    )


def discrete_limit_terms(k1: float, k3: float, boundary: float, l_s: float, tc: float
                         ) -> tuple[float, float]:
    """``(k1·Tc/Φ, |k3|·Tc²/(L_s·Φ))``: the forward-Euler observer is stable while the first is
    below 1 and the second below the first (Theory, "The sliding-mode observer")."""
    return k1 * tc / boundary, abs(k3) * tc**2 / (l_s * boundary)


def discrete_limit_violation(k1: float, k3: float, boundary: float, l_s: float, tc: float
                             ) -> str:
    """What breaks the forward-Euler limits (Theory, "The sliding-mode observer"), or ``""``."""
    k1_term, k3_term = discrete_limit_terms(k1, k3, boundary, l_s, tc)
    if k1_term >= K1_LIMIT:
        return (f"k1·Tc/Φ = {k1_term:.3g} must be < 1 for the observer to be stable at the "
                "control period (lower the bandwidth or widen observer.boundary_layer)")
    if k3_term >= k1_term:
        return (f"|k3|·Tc²/(L_s·Φ) = {k3_term:.3g} must be < k1·Tc/Φ = {k1_term:.3g} for the "
                "observer to be stable at the control period")
    return ""


def new_smo_source_state(params: SMOParams, signals: np.ndarray) -> SMOState:
    """Observers at rest, the nominal inductance."""
    signals[Signal.INDUCTANCE_EST] = params.inductance_s
    return SMOState(smo.new_smo_state(params.inductance_s), ep.new_emf_position_state(),
                    so.new_speed_observer_state())


@njit(cache=True, inline=INLINE)
def estimate(params, tables, state, k, meas, last_legs, aligning, mode, direction, signals,
             timer):
    """Observer over the last period, then the EMF angle in the sense of rotation.

    The sense comes from the observed speed once running (low-passed against its noise), from
    the commanded ``direction`` before: turning backwards the EMF vector points opposite to
    ``f(θ)``.
    """
    tc = params.control_period
    observer = state.speed_observer
    i_a, i_b, i_c = meas.currents
    i_alpha, i_beta = clarke(i_a, i_b, i_c)
    v_alpha, v_beta = _observer_voltage(meas, params.voltage_from_switches, last_legs)
    smo.smo_update(state.smo, i_alpha, i_beta, v_alpha, v_beta, params, tc, aligning)
    e_alpha, e_beta = state.smo[smo.E_ALPHA], state.smo[smo.E_BETA]
    emf = smo.emf_magnitude(state.smo)
    sense = ep.turn_sense(state.emf_position, e_alpha, e_beta, tc)
    if mode == RUNNING:
        rotation = ep.rotation_sense(state.emf_position, observer[so.SPEED], direction, tc)
    else:
        rotation = float(direction)
    theta_emf = ep.emf_angle(rotation * e_alpha, rotation * e_beta, tables.psi_start,
                             tables.theta_of_psi)
    unit = ep.unit_emf_magnitude(theta_emf, params.shape_kind, params.half_ramp_rad)
    speed_magnitude = emf / (params.ke * unit)
    # Signed by the observer once running: the turning sense of a noisy ê flickers at low speed.
    speed_emf = (rotation if mode == RUNNING else sense) * emf / (params.ke * unit)
    # The observer's EMF lags by 2ζ/ω_o: put that back using the observed speed.
    theta_e = theta_emf + observer[so.SPEED] * params.pole_pairs * params.lag_time
    signals[Signal.SPEED_EMF_RPM] = speed_emf
    signals[Signal.E_ALPHA_EST] = e_alpha
    signals[Signal.E_BETA_EST] = e_beta
    signals[Signal.INDUCTANCE_EST] = smo.identified_inductance(state.smo)
    return PositionEstimate(theta_e, observer[so.SPEED], sense, mode == RUNNING, emf,
                            speed_emf, speed_magnitude, observer[so.LOAD_TORQUE])


@njit(cache=True, inline=INLINE)
def correct(params, state, estimate, torque_est, inertia, damping, handover_speed):
    """The speed observer takes this period's angle and torque estimate; ``(ω̂, EMF speed)``."""
    observer = state.speed_observer
    tc = params.control_period
    so.relock_if_slipped(observer, estimate.theta_e, estimate.speed_emf, handover_speed, tc)
    so.speed_observer_update(observer, estimate.theta_e, torque_est, params.pole_pairs, inertia,
                             damping, params.speed_pole, params.speed_weight, tc)
    return observer[so.SPEED], observer[so.EMF_SPEED]


@njit(cache=True, inline=INLINE)
def start(params, state, theta_e, speed) -> None:
    """Hand-over: the speed observer starts from the EMF angle and speed."""
    so.start_speed_observer(state.speed_observer, theta_e, speed)


@njit(cache=True, inline=INLINE)
def stop(params, state) -> None:
    """Hand-back or loss of sync: the speed observer is cleared (the record shows no estimate
    until the next hand-over) and the sense of rotation is taken afresh then."""
    so.start_speed_observer(state.speed_observer, 0.0, 0.0)
    ep.restart_rotation_sense(state.emf_position)


@njit(cache=True, inline=INLINE)
def catch(params, tables, state, sense, speed) -> float:
    """Catch a coasting rotor turning in ``sense`` at ``speed``: restart the speed observer
    from the EMF angle of the floating terminals in that sense; return that angle."""
    e_alpha, e_beta = state.smo[smo.E_ALPHA], state.smo[smo.E_BETA]
    theta_e = ep.emf_angle(sense * e_alpha, sense * e_beta, tables.psi_start,
                           tables.theta_of_psi)
    theta_e += speed * params.pole_pairs * params.lag_time
    so.start_speed_observer(state.speed_observer, theta_e, speed)
    ep.restart_rotation_sense(state.emf_position)
    return theta_e


@njit(cache=True, inline=INLINE)
def locked(params, state, direction) -> bool:
    """The speed observer turns in ``direction`` and agrees with the EMF speed."""
    return so.is_locked(state.speed_observer, direction)


@njit(cache=True, inline=INLINE)
def _observer_voltage(meas, from_switches: bool, last_legs) -> tuple[float, float]:
    """Stationary-frame voltage over the last period: measured, or from the switch states.

    Rebuilt from the switch states, a leg with both switches off is taken at the mid-point of
    the two conducting legs: the floating phase's voltage, which carries its EMF, is lost.
    """
    if not from_switches:
        v_a, v_b, v_c = meas.terminal_voltages
        return clarke(v_a, v_b, v_c)
    vdc = meas.dc_voltage
    legs = last_legs
    v_a, v_b, v_c = _switched(legs[0], vdc), _switched(legs[1], vdc), _switched(legs[2], vdc)
    on_count = (legs[0] != 0) + (legs[1] != 0) + (legs[2] != 0)
    middle = (v_a + v_b + v_c) / on_count if on_count > 0 else 0.5 * vdc  # off legs add 0
    if legs[0] == 0:
        v_a = middle
    if legs[1] == 0:
        v_b = middle
    if legs[2] == 0:
        v_c = middle
    return clarke(v_a, v_b, v_c)


@njit(cache=True, inline=INLINE)
def _switched(leg: int, vdc: float) -> float:
    """Terminal voltage a conducting switch sets: Vdc for the upper, 0 for the lower (and 0
    for a leg that is off, filled in by the caller)."""
    return vdc if leg > 0 else 0.0


SMO = register(Part(
    kind="position", name="smo", params_type=SMOParams, build=build_smo,
    new_state=new_smo_source_state, sensorless=True,
    functions={"estimate": estimate, "correct": correct, "start": start, "stop": stop,
               "catch": catch, "locked": locked},
    compare_on=("dtc", "six_step"),
))
