"""Numeric parameter records handed to the compiled loop.

These are plain ``NamedTuple`` s of floats, ints and arrays, all SI, so that numba compiles them
and the loop reads like the equations of (Theory, "The machine") and of the drive (Theory,
"Direct torque control"). :mod:`bldcsim.build` turns validated :class:`~bldcsim.config.Settings`
into them (the load's record through its kind, :func:`bldcsim.loads.load_params`); nothing else
in the package builds them.

The controller's records hold scalars only and its arrays are kept apart in
:class:`ControllerTables`: compiled code reference-counts every array in a record each time the
record is passed on, which at every control period cost more than the controller's arithmetic.
"""

from typing import NamedTuple

import numpy as np


class MotorParams(NamedTuple):
    """A motor as the equations read it (paper Table 2, and (Theory, "The machine")): the
    plant's true one, or the controller's nominal model of it."""

    pole_pairs: float  # P/2
    resistance: float  # Ω per phase
    inductance_s: float  # H, L_s = L − M (unsaturated)
    ke: float  # V·s/rad, phase EMF flat top per mechanical rad/s
    inertia: float  # kg·m²
    damping: float  # N·m·s/rad
    friction_torque: float  # N·m, Coulomb
    shape_kind: int  # emf_shapes.SHAPE_*
    half_ramp_rad: float  # half the trapezoid ramp width, electrical rad


class PlantParams(NamedTuple):
    """The true machine, inverter and shaft."""

    motor: MotorParams
    saturation_kind: int  # model.saturation.SATURATION_*
    knee_current: float  # A, the saturation's current scale (model.saturation)
    saturated_inductance: float  # H, SATURATION_CURRENT: L_s at and beyond twice the knee
    inductance_swing: float  # SATURATION_MAGNET: share of L_s the magnet's axis gains or loses
    winding: NamedTuple  # model.winding.StarWinding or DeltaWinding
    dc_voltage: float  # V, the supply's (and a stiff link's) voltage
    diode_drop: float  # V
    on_resistance: float  # Ω, a conducting switch
    switch_energy_per_va: float  # J/(V·A), lost per switch turn-on or turn-off
    dead_time: float  # s, both switches of a reversing leg off
    current_limit: float  # A, cycle-by-cycle limit of the inverter (inf: none)
    shaft_locked: bool  # a brake holds the rotor at standstill
    dc_capacitance: float  # F, 0: a stiff link (see model.dc_link)
    supply_conductance: float  # S, 1/R_s
    supply_sinks_current: bool
    sink_conductance: float  # S, 1/R_sink of a supply that does not sink current (0: none)
    sink_current_max: float  # A, the most that sink takes
    brake_conductance: float  # S, 1/R_brake, 0: no chopper
    brake_voltage: float  # V, the chopper's switch-on level


class LoadParams(NamedTuple):
    """Load torque profile; positive torque brakes forward rotation (:mod:`bldcsim.loads`)."""

    kind: int  # the kind's code (bldcsim.loads.code)
    torque: float  # N·m
    initial_torque: float  # N·m
    time: float  # s
    ramp_duration: float  # s
    fan_speed: float  # rad/s (mechanical) at which a fan load draws ``torque``
    table_time: np.ndarray
    table_torque: np.ndarray
    own: tuple  # the kind's record of its own settings ([load.<kind>]); () for none


class ComparatorFrontEnd(NamedTuple):
    """The ESC's comparator front end as the position "sensor" it replaces
    (:mod:`bldcsim.model.comparator`): the divider's RC, the comparator's hysteresis and its
    input noise."""

    time_constant: float  # s, τ (0: none)
    hysteresis: float  # V, h (0: none)
    noise: float  # V rms, σ
    noise_time_constant: float  # s, 1/(2π·f_n)


class SensorParams(NamedTuple):
    """What the drive measures and how badly."""

    current_noise: float  # A rms
    current_offset: float  # A
    voltage_noise: float  # V rms
    position: NamedTuple  # model.sensors.EncoderSensor, HallSensors, NoPositionSensor or
    # ComparatorFrontEnd
    seed: int
    terminal_samples: bool  # sample the terminals at each control instant (else NaN)


class ReferenceParams(NamedTuple):
    """Speed reference profile (mechanical rad/s)."""

    kind: int  # REFERENCE_*
    speed: float
    initial_speed: float
    time: float
    ramp_duration: float


class StartupParams(NamedTuple):
    """Two-step alignment, go or a start from rest, hand-over, supervision (Theory,
    "Start-up from standstill")."""

    first_steps: int  # control periods of the first alignment step
    second_steps: int  # control periods of the second alignment step
    pwm_steps: int  # control periods per alignment PWM period
    pwm_on_steps: int  # of which the vector is applied
    ripple_steps: int  # periods each half of the off-time's identification ripple lasts (0: none)
    handover_emf: float  # V
    handover_speed: float  # mechanical rad/s at which the EMF reaches handover_emf
    handover_hold_steps: int  # control periods the EMF must stay above the hand-over level
    go_torque: float  # N·m
    go_acceleration: float  # electrical rad/s² the go's angle ramps at (0: the fixed go)
    go_top_speed: float  # electrical rad/s at which that ramp stops accelerating
    from_rest: bool  # the source commutates from the parked rotor on (a crossing detector)
    start_torque: float  # N·m, the torque reference of such a start
    park_shift: float  # electrical rad the load at t = 0 holds the parked rotor off (forward +)
    still_speed: float  # mechanical rad/s below which such a start takes the rotor as still
    still_current: float  # A the parking pair carries once the rotor no longer creeps
    still_hold_steps: int  # control periods it must stay so before the start
    timeout_steps: int  # control periods an attempt may take to hand over
    retries: int  # attempts begun again after a timeout before the drive trips
    detect: bool  # the first start begins with the initial position detection (control.ipd)
    detection_directions: int  # 6 or 12
    pulse_steps: int  # control periods of each detection pulse
    pulse_wait_steps: int  # control periods with the legs off after each


class LossOfSyncParams(NamedTuple):
    """Loss-of-synchronism detection, coast, catch and restarts (control.loss_of_sync)."""

    enabled: bool
    detection_steps: int  # control periods an inconsistency must last
    filter_weight: float  # Tc/τ of the detection's low-passes
    coast_steps: int  # control periods of coasting before the catch
    retries: int  # restarts after a loss of sync before the drive trips


class ControllerParams(NamedTuple):
    """The controller's own, nominal view of the drive, its parts and its tuning.

    ``commutation``, ``position``, ``speed_law`` and ``shaft`` are the chosen parts' own
    records (:mod:`bldcsim.control.parts`); their types select the parts' compiled functions.
    """

    motor: MotorParams  # the nominal model, [control.motor] over [motor]
    control_period: float  # s, Tc
    speed_steps: int  # control periods per speed-loop period
    torque_limit: float  # N·m
    commutation_brakes: bool  # the commutation stage can produce a torque against the rotation
    trip_current: float  # A, latched over-current trip on the measured currents (inf: none)
    overvoltage: float  # V, latched over-voltage trip on the measured link voltage (inf: none)
    reference: ReferenceParams
    commutation: NamedTuple
    position: NamedTuple
    speed_law: NamedTuple
    shaft: NamedTuple  # the shaft estimator's record (bldcsim.control.parts)
    startup: StartupParams
    loss_of_sync: LossOfSyncParams


class ControllerTables(NamedTuple):
    """The controller's constant arrays (see the module docstring for why they stand apart)."""

    reference_time: np.ndarray  # s, speed-reference table (REFERENCE_TABLE)
    reference_speed: np.ndarray  # mechanical rad/s, at reference_time
    psi_start: float  # rad, EMF-vector angle of theta_of_psi[0]
    theta_of_psi: np.ndarray  # rad, rotor angle on a uniform EMF-angle grid (emf_position)


class SimulationParams(NamedTuple):
    """The three rates of the loop and the initial state."""

    period: float  # s, the control period
    intervals: int  # equal plant intervals a control period is cut into (before its events)
    control_steps: int  # control periods in the run
    log_period: float  # s, between logged samples
    rows: int  # logged samples in the whole run
    initial_angle_m: float  # rad
    initial_speed_m: float  # rad/s


REFERENCE_STEP, REFERENCE_RAMP, REFERENCE_TABLE = range(3)
REFERENCE_KINDS = {"step": 0, "ramp": 1, "table": 2}
