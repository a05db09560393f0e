"""Turn validated settings into the numeric records of :mod:`bldcsim.params`."""

import math
import os

import numpy as np

from bldcsim.config import ConfigError, MotorSettings, Settings, plant_step, whole_ratio
from bldcsim.control import catalog  # noqa: F401  registers the parts bldcsim ships
from bldcsim.control import loss_of_sync as ls
from bldcsim.control.emf_position import angle_table, identity_angle_table
from bldcsim.control.ipd import WAIT_MARGIN_STEPS, detection_pulse_steps
from bldcsim.control.motor_model import (
    RPM_TO_RAD_S,
    inductance_s,
    rated_emf,
    shape_kind,
)
from bldcsim.control.parts import controller_parts, find, names
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.model.faults import FaultParams, no_faults
from bldcsim.model.saturation import SATURATION_KINDS
from bldcsim.model.sensors import POSITION_SENSORS, HallSensors
from bldcsim.model.winding import DeltaWinding, StarWinding
from bldcsim.params import (
    LOAD_KINDS,
    REFERENCE_KINDS,
    ControllerParams,
    ControllerTables,
    LoadParams,
    LossOfSyncParams,
    MotorParams,
    PlantParams,
    ReferenceParams,
    SensorParams,
    SimulationParams,
    StartupParams,
)
from bldcsim.signals import COLUMNS

ALIGN_CURRENT_SHARE = 0.75  # alignment current, share of the torque limit's current
ALIGN_SETTLING = 2.5  # alignment time in time constants of the rotor's slowest mode
STARTUP_TIMEOUT_FACTOR = 3.0  # default start-up timeout / expected alignment and go time
STILL_SWING_RAD = math.radians(5.0)  # a rotor swinging less than this (electrical) is still
STILL_CURRENT_SHARE = 0.5  # of the parking pair's steady current: no longer creeping
STILL_WAIT_SWINGS = 20.0  # periods of the swing a start from rest's timeout allows it to settle
START_TORQUE_SHARE = 0.5  # of the torque the go leaves over the load: a start from rest's
GO_LEAD_WORK = 1.5  # ∫ sin δ dδ from the go's 120° lead to alignment: its work / (T_go/p)
GO_REACH_MARGIN = 1.5  # the fixed go must reach this many times the hand-over speed
GO_RAMP_TOP = 2.0  # a ramped go stops accelerating at this many times the hand-over speed
ALIGN_RIPPLE_SHARE = 0.125  # identification ripple p-p, share of the alignment current
ALIGN_PWM_MIN_STEPS = 4
ALIGN_PWM_MAX_STEPS = 50


def motor_params(motor: MotorSettings) -> MotorParams:
    """A motor's record: the plant's true one, or the controller's nominal model."""
    return MotorParams(
        pole_pairs=motor.poles / 2.0,
        resistance=motor.resistance,
        inductance_s=inductance_s(motor),
        ke=motor.ke,
        inertia=motor.inertia,
        damping=motor.damping,
        friction_torque=motor.friction_torque,
        shape_kind=shape_kind(motor),
        half_ramp_rad=half_ramp_rad(motor.flat_top_deg),
    )


def plant_params(settings: Settings) -> PlantParams:
    """The true machine and inverter."""
    m, inv = settings.motor, settings.inverter
    return PlantParams(
        motor=motor_params(m),
        saturation_kind=SATURATION_KINDS[m.saturation.kind],
        knee_current=m.saturation.knee_current or math.inf,
        saturated_inductance=m.saturation.saturated_inductance or inductance_s(m),
        inductance_swing=m.saturation.inductance_swing or 0.0,
        winding=(DeltaWinding(m.zero_sequence_inductance or 3.0 * inductance_s(m))
                 if m.winding == "delta" else StarWinding()),
        dc_voltage=inv.dc_voltage,
        diode_drop=inv.diode_drop,
        on_resistance=inv.on_resistance,
        switch_energy_per_va=(inv.switch_energy / (inv.dc_voltage * inv.switch_energy_current)
                              if inv.switch_energy > 0.0 else 0.0),
        dead_time=inv.dead_time,
        current_limit=inv.current_limit or math.inf,
        shaft_locked=settings.load.kind == "locked",
        dc_capacitance=inv.dc_capacitance or 0.0,
        supply_conductance=1.0 / inv.supply_resistance,
        supply_sinks_current=inv.supply_sinks_current,
        sink_conductance=(1.0 / inv.supply_sink_resistance
                          if inv.supply_sink_resistance else 0.0),
        sink_current_max=inv.supply_sink_current_max or math.inf,
        brake_conductance=1.0 / inv.brake_resistance if inv.brake_resistance else 0.0,
        brake_voltage=inv.brake_voltage or math.inf,
    )


def load_params(settings: Settings) -> LoadParams:
    """The load torque profile."""
    ld = settings.load
    fan_rpm = ld.fan_speed_rpm or settings.motor.rated_speed_rpm
    return LoadParams(
        kind=LOAD_KINDS[ld.kind],
        torque=ld.torque,
        initial_torque=ld.initial_torque,
        time=ld.time,
        ramp_duration=ld.ramp_duration,
        fan_speed=fan_rpm * RPM_TO_RAD_S,
        table_time=np.asarray(ld.table_time or [0.0, 1.0], dtype=np.float64),
        table_torque=np.asarray(ld.table_torque or [0.0, 0.0], dtype=np.float64),
    )


def sensor_params(settings: Settings) -> SensorParams:
    """The sensors' imperfections and the position sensor the controller reads: none for a
    sensorless position source, whatever the shaft carries, or the source's own front end
    (the comparator's). The terminals are sampled at the control instants where the position
    source or the commutation stage asks for them (``Part.samples_terminals``)."""
    s = settings.sensors
    chosen = controller_parts(settings)
    source, stage = find("position", chosen["position"]), find("commutation", chosen["commutation"])
    front_end = source.front_end(settings) if source.front_end is not None else None
    return SensorParams(
        current_noise=s.current_noise,
        current_offset=s.current_offset,
        voltage_noise=s.voltage_noise,
        position=(POSITION_SENSORS["none"] if source.sensorless
                  else front_end if front_end is not None
                  else POSITION_SENSORS["none"] if source.front_end is not None
                  else HallSensors(math.radians(s.hall_offset_deg)) if s.position == "hall"
                  else POSITION_SENSORS[s.position]),
        seed=s.seed,
        terminal_samples=any(part.samples_terminals is not None
                             and part.samples_terminals(settings) for part in (source, stage)),
    )


def reference_params(settings: Settings) -> ReferenceParams:
    """The speed reference profile in mechanical rad/s (its table: :func:`controller_tables`)."""
    r = settings.reference
    return ReferenceParams(
        kind=REFERENCE_KINDS[r.kind],
        speed=r.speed_rpm * RPM_TO_RAD_S,
        initial_speed=r.initial_speed_rpm * RPM_TO_RAD_S,
        time=r.time,
        ramp_duration=r.ramp_duration,
    )


def _reference_table_speed(settings: Settings) -> np.ndarray:
    """The speed-reference table's speeds, mechanical rad/s (a flat stand-in when unused)."""
    return np.asarray(settings.reference.table_speed_rpm or [0.0, 0.0],
                      dtype=np.float64) * RPM_TO_RAD_S


def _angle_table(settings: Settings, nominal: MotorSettings) -> tuple[float, np.ndarray]:
    """The EMF-angle table of the controller's motor (:func:`emf_position.angle_table`)."""
    try:
        return angle_table(shape_kind(nominal), half_ramp_rad(nominal.flat_top_deg))
    except ValueError as error:
        if find("position", controller_parts(settings)["position"]).sensorless:
            name = ("control.motor.flat_top_deg" if settings.control.motor.flat_top_deg
                    is not None else "motor.flat_top_deg")
            raise ConfigError(
                f"{name}: the sensorless drive needs a flat top of at most 120° ({error}: "
                "the EMF vector stands still at the hexagon's corners)") from error
        return identity_angle_table()  # never used by a sensored drive


def startup_params(settings: Settings, nominal: MotorSettings, from_rest: bool = False
                   ) -> StartupParams:
    """Alignment PWM and timing from the motor, hand-over level from its rated EMF, and for a
    crossing-based source (``from_rest``) the torque of its start.

    The alignment current defaults to 3/4 of the current of the torque limit; the duty that
    gives it is ``I·2R/Vdc``. About its parking angle the rotor sees the stiffness
    ``K = p·Ke·I·(slope of f)`` and, in voltage mode, the electrical damping
    ``B_e = (2·Ke)²/(2R)`` of the shorted pair; the alignment lasts ``ALIGN_SETTLING`` time
    constants of the slowest root of ``J·s² + (B + B_e)·s + K`` unless given. ``B_e`` holds
    while the pair's EMFs differ, away from the parking angle; at the angle itself it vanishes,
    so this time is about right for an over-damped rotor and short for a swinging one.

    A start from rest parks the rotor without the identification ripple (it identifies
    nothing) and waits, after the second alignment step, until the rotor's swing about the
    parking angle is below :data:`STILL_SWING_RAD`: its speed below ``Ω·STILL_SWING_RAD/p``,
    ``Ω = √(K/J)``, and the pair's current above :data:`STILL_CURRENT_SHARE` of the alignment
    duty's ``D·Vdc/(2R)`` (a creeping rotor's EMF holds it off), for half a period of the
    swing, ``π/Ω``; the load at t = 0 holds the rotor
    ``−T_L/(Ke·I·f′)`` (electrical) off the parking angle. It accelerates, unless told otherwise, at
    :data:`START_TORQUE_SHARE` of what the go torque leaves over the load at t = 0 and the
    friction at the hand-over speed, on the nominal J (:func:`start_acceleration`).

    An attempt times out, unless told otherwise, after ``STARTUP_TIMEOUT_FACTOR`` times the
    alignment time plus the time to the hand-over speed at the go torque (no load) and the
    hand-over hold (from rest: the hand-over crossings at the start's acceleration and
    :data:`STILL_WAIT_SWINGS` periods of the swing): 1.08 s for Table 2.

    An initial position detection (``startup.method = "ipd"``) pulses for
    :func:`~bldcsim.control.ipd.detection_pulse_steps`, each pulse followed by as long with the
    legs off plus :data:`~bldcsim.control.ipd.WAIT_MARGIN_STEPS`.

    Raises
    ------
    ConfigError
        If the timeout does not exceed the alignment time, so that no attempt could hand over,
        the go torque cannot start the load, or a detection is asked of a crossing source or
        cannot pulse (:func:`detection_pulse_steps`).
    """
    st, c = settings.startup, settings.control
    tc = c.control_period
    current = st.align_current or ALIGN_CURRENT_SHARE * c.torque_limit / (2.0 * nominal.ke)
    duty = min(current * 2.0 * nominal.resistance / settings.inverter.dc_voltage, 1.0)
    time_constant = (nominal.inductance - nominal.mutual_inductance) / nominal.resistance
    pwm_steps = max(ALIGN_PWM_MIN_STEPS,
                    min(ALIGN_PWM_MAX_STEPS, int(0.1 * time_constant / tc)))
    if nominal.backemf == "sinusoidal":
        slope = math.sqrt(3.0)
    else:
        slope = 1.0 / half_ramp_rad(nominal.flat_top_deg)
    stiffness = nominal.poles / 2.0 * nominal.ke * current * slope
    damping = nominal.damping + (2.0 * nominal.ke) ** 2 / (2.0 * nominal.resistance)
    roots = np.roots([nominal.inertia, damping, stiffness])
    align_time = st.align_time or ALIGN_SETTLING / float(np.min(np.abs(roots.real)))
    align_steps = max(2, int(round(align_time / tc)))
    pwm_on_steps = max(1, int(round(duty * pwm_steps)))
    handover_speed = st.handover_emf_fraction * nominal.rated_speed_rpm * RPM_TO_RAD_S
    go_torque = st.go_torque_fraction * c.torque_limit
    pole_pairs = nominal.poles / 2.0
    swing_frequency = math.sqrt(stiffness / nominal.inertia)  # rad/s, about the parking angle
    start_torque, park_shift = 0.0, 0.0
    if from_rest:
        # The load at the start holds the parked rotor off the parking angle, within its ramp.
        park_shift = -_starting_load(settings, 0.0) / (nominal.ke * current * slope)
        park_shift = min(max(park_shift, -math.pi / 6.0), math.pi / 6.0)
        acceleration, start_torque = start_acceleration(settings, nominal, handover_speed,
                                                        go_torque)
        # From rest at the start of Θ1 to the last of the hand-over crossings.
        angle = (st.handover_crossings - 0.5) * math.pi / 3.0 / pole_pairs
        # and the wait for the swing about the parking angle to die out
        go_time = (math.sqrt(2.0 * angle / acceleration)
                   + STILL_WAIT_SWINGS * 2.0 * math.pi / swing_frequency)
        go_acceleration = 0.0
    elif fixed_go_reach(nominal, go_torque) >= GO_REACH_MARGIN * handover_speed:
        go_time = nominal.inertia * handover_speed / go_torque + st.handover_hold_time
        go_acceleration = 0.0
    else:  # the fixed vector cannot bring the rotor to the hand-over speed: ramp its angle
        acceleration, _ = start_acceleration(settings, nominal, handover_speed, go_torque)
        go_time = handover_speed / acceleration + st.handover_hold_time
        go_acceleration = acceleration * pole_pairs
    if from_rest and st.method == "ipd":
        raise ConfigError(
            f"startup.method: 'ipd' goes from the detected angle on the go's torque until the "
            f"source sees the EMF; the crossing source {settings.control.position!r} starts "
            "from a parked rotor only; set startup.method = 'align'")
    pulse_steps = detection_pulse_steps(settings, nominal, current) if st.method == "ipd" else 1
    timeout = st.timeout or STARTUP_TIMEOUT_FACTOR * (align_steps * tc + go_time)
    if timeout <= align_steps * tc:
        raise ConfigError(
            f"startup.timeout: must exceed the alignment time ({align_steps * tc:.4g} s; got "
            f"{timeout:g})")
    return StartupParams(
        first_steps=max(1, align_steps // 3),
        second_steps=max(1, align_steps - align_steps // 3),
        pwm_steps=pwm_steps,
        pwm_on_steps=pwm_on_steps,
        ripple_steps=(ripple_steps(settings, nominal, current)
                      if settings.observer.identify_inductance and not from_rest else 0),
        handover_emf=st.handover_emf_fraction * rated_emf(nominal),
        handover_speed=handover_speed,
        handover_hold_steps=max(1, int(round(st.handover_hold_time / tc))),
        go_torque=go_torque,
        go_acceleration=go_acceleration,
        go_top_speed=GO_RAMP_TOP * handover_speed * pole_pairs,
        from_rest=from_rest,
        start_torque=start_torque,
        park_shift=park_shift,
        still_speed=swing_frequency * STILL_SWING_RAD / pole_pairs,
        still_current=STILL_CURRENT_SHARE * pwm_on_steps / pwm_steps
        * settings.inverter.dc_voltage / (2.0 * nominal.resistance),
        still_hold_steps=max(1, int(round(math.pi / swing_frequency / tc))),
        timeout_steps=max(1, int(round(timeout / tc))),
        retries=st.retries,
        detect=st.method == "ipd",
        detection_directions=st.ipd_directions,
        pulse_steps=pulse_steps,
        pulse_wait_steps=pulse_steps + WAIT_MARGIN_STEPS,
    )


def fixed_go_reach(nominal: MotorSettings, go_torque: float) -> float:
    """The fastest the paper's go, a fixed vector at the go torque, turns the parked rotor,
    mechanical rad/s: its work from the 120° lead to alignment, ``1.5·T_go/p`` (a sinusoidal
    torque-angle curve, :data:`GO_LEAD_WORK`), all kinetic, ``√(2·1.5·T_go/(p·J))``."""
    return math.sqrt(2.0 * GO_LEAD_WORK * go_torque / (nominal.poles / 2.0 * nominal.inertia))


def start_acceleration(settings: Settings, nominal: MotorSettings, end_speed: float,
                       go_torque: float) -> tuple[float, float]:
    """``(α [mechanical rad/s²], T [N·m])``: a start from rest's acceleration and the torque
    it needs.

    Unless ``startup.acceleration_rpm_per_s`` gives α, it is :data:`START_TORQUE_SHARE`
    of ``(T_go − T_L − B·ω_h)/J``, with the load at t = 0 (a fan's at the hand-over speed
    ``ω_h``); the torque is ``J·α + T_L + B·ω_h``.

    Raises
    ------
    ConfigError
        If the go torque does not exceed what the load and the friction take.
    """
    st = settings.startup
    load = _starting_load(settings, end_speed)
    spare = go_torque - load - nominal.damping * end_speed
    if st.acceleration_rpm_per_s is not None:
        acceleration = st.acceleration_rpm_per_s * RPM_TO_RAD_S
    elif spare > 0.0:
        acceleration = START_TORQUE_SHARE * spare / nominal.inertia
    else:
        raise ConfigError(
            f"startup.go_torque_fraction: the go torque {go_torque:.4g} N·m does not exceed the "
            f"load at the start and the friction ({go_torque - spare:.4g} N·m), so the motor "
            "cannot be started")
    return acceleration, nominal.inertia * acceleration + go_torque - spare


def _starting_load(settings: Settings, speed: float) -> float:
    """The load torque at t = 0 (a fan's at ``speed``, mechanical rad/s), N·m."""
    ld = settings.load
    if ld.kind == "constant":
        return ld.torque
    if ld.kind == "fan":
        fan = (ld.fan_speed_rpm or settings.motor.rated_speed_rpm) * RPM_TO_RAD_S
        return ld.torque * (speed / fan) ** 2
    if ld.kind in ("step", "ramp"):
        return ld.torque if ld.kind == "step" and ld.time <= 0.0 else ld.initial_torque
    if ld.kind == "table":
        return float(np.interp(0.0, ld.table_time, ld.table_torque))
    return 0.0


def ripple_steps(settings: Settings, nominal: MotorSettings, align_current: float) -> int:
    """Control periods the alignment holds each half of its identification ripple.

    A vector held for ``m`` periods moves the current by ``m·Vdc·Tc/(2·L_s)``; the ripple is
    made as large as :data:`ALIGN_RIPPLE_SHARE` of the alignment current allows (the longer
    the hold, the less current noise the inductance estimate takes from its end points), but
    at least one period.
    """
    tc = settings.control.control_period
    step = settings.inverter.dc_voltage * tc / (
        2.0 * (nominal.inductance - nominal.mutual_inductance))
    return max(1, int(ALIGN_RIPPLE_SHARE * align_current / step))


def loss_of_sync_params(settings: Settings, nominal: MotorSettings) -> LossOfSyncParams:
    """Detection times from the speed observer's pole, coast time from the motor.

    The detection's low-pass and its default time are multiples of ``1/p_o``
    (:mod:`bldcsim.control.loss_of_sync`). The coast lasts until the torque limit's current
    ``I = T_max/(2·Ke)`` has died out against the DC link (``2·L_s·I/Vdc``) and the catch
    filter has settled on the floating terminals' EMF.
    """
    pr, c = settings.protection, settings.control
    tc = c.control_period
    pole = settings.observer.speed_pole
    detection_time = pr.sync_detection_time or ls.DETECTION_POLE_TIMES / pole
    current = c.torque_limit / (2.0 * nominal.ke)
    decay_time = (2.0 * (nominal.inductance - nominal.mutual_inductance) * current
                  / settings.inverter.dc_voltage)
    coast_time = decay_time + ls.CATCH_FILTER_SETTLING * ls.CATCH_FILTER_TIME_CONSTANT_S
    return LossOfSyncParams(
        enabled=pr.loss_of_sync,
        detection_steps=max(1, int(round(detection_time / tc))),
        filter_weight=min(tc * pole / ls.FILTER_POLE_TIMES, 1.0),
        coast_steps=max(1, int(round(coast_time / tc))),
        retries=pr.sync_retries,
    )


def _check_sense_of_source(settings: Settings, source_sensorless: bool) -> None:
    """``control.sensorless`` says what the position source is.

    Raises
    ------
    ConfigError
        If ``control.position`` names a source of the other sort.
    """
    c = settings.control
    if source_sensorless != c.sensorless:
        what = "is a sensorless source" if source_sensorless else "reads a position sensor"
        raise ConfigError(
            f"control.position: {c.position!r} {what}, but control.sensorless = "
            f"{str(c.sensorless).lower()} (set it to {str(source_sensorless).lower()})")


def controller_params(settings: Settings) -> ControllerParams:
    """The controller's nominal motor model (``[control.motor]`` over ``[motor]``), its parts
    and its tuning.

    Raises
    ------
    ConfigError
        If a part is unknown or its design rules refuse the settings.
    """
    c = settings.control
    m = c.motor.resolve(settings.motor)
    chosen = {kind: find(kind, name) for kind, name in controller_parts(settings).items()}
    _check_sense_of_source(settings, chosen["position"].sensorless
                           or chosen["position"].front_end is not None)
    if not settings.observer.rls.enabled and c.shaft_estimator not in (None, "none"):
        raise ConfigError(
            f"control.shaft_estimator: {c.shaft_estimator!r}, but observer.rls.enabled = false "
            "asks for none (leave one of them out)")
    if chosen["speed_law"].settling_time is None and settings.verdict.settling_time is None:
        raise ConfigError(
            f"verdict.settling_time: the speed law {c.speed_controller!r} states no settling "
            "time of its own; give the time the verdict allows after each change [s]")
    commutation = chosen["commutation"].build(settings, m)
    brakes = chosen["commutation"].brakes is None or chosen["commutation"].brakes(commutation)
    return ControllerParams(
        motor=motor_params(m),
        control_period=c.control_period,
        speed_steps=whole_ratio(c.speed_period, c.control_period, "control.speed_period",
                                "control.control_period"),
        torque_limit=c.torque_limit,
        commutation_brakes=brakes,
        trip_current=settings.protection.trip_current or math.inf,
        overvoltage=settings.protection.overvoltage or math.inf,
        reference=reference_params(settings),
        commutation=commutation,
        position=chosen["position"].build(settings, m),
        speed_law=chosen["speed_law"].build(settings, m),
        shaft=chosen["shaft"].build(settings, m),
        startup=startup_params(settings, m, chosen["position"].startup == "from_rest"),
        loss_of_sync=loss_of_sync_params(settings, m),
    )


def controller_tables(settings: Settings) -> ControllerTables:
    """The controller's arrays: the speed-reference table and the EMF-angle table."""
    psi_start, theta_of_psi = _angle_table(settings, settings.control.motor.resolve(settings.motor))
    return ControllerTables(
        reference_time=np.asarray(settings.reference.table_time or [0.0, 1.0],
                                  dtype=np.float64),
        reference_speed=_reference_table_speed(settings),
        psi_start=psi_start,
        theta_of_psi=theta_of_psi,
    )


PHASES = {"a": 0, "b": 1, "c": 2}


def fault_params(settings: Settings) -> FaultParams:
    """The injected faults' activation times and values; where a kind repeats for the same
    switch, phase or sensor, the earliest entry counts."""
    f = no_faults()
    sag = None
    for fault in sorted(settings.faults, key=lambda entry: entry.time):
        if fault.kind == "open_switch":
            index = (PHASES[fault.leg], 0 if fault.switch == "upper" else 1)
            f.open_switch_time[index] = min(f.open_switch_time[index], fault.time)
        elif fault.kind == "open_phase":
            x = PHASES[fault.phase]
            f.open_phase_time[x] = min(f.open_phase_time[x], fault.time)
        elif fault.kind == "hall_stuck":
            j = fault.sensor - 1
            if fault.time < f.hall_stuck_time[j]:
                f.hall_stuck_time[j], f.hall_stuck_level[j] = fault.time, fault.level
        elif fault.kind in ("current_sensor_gain", "current_sensor_offset"):
            x = PHASES[fault.phase]
            times, values = ((f.current_gain_time, f.current_gain)
                             if fault.kind == "current_sensor_gain"
                             else (f.current_offset_time, f.current_offset))
            if fault.time < times[x]:
                times[x], values[x] = fault.time, fault.value
        elif sag is None:  # dc_voltage_sag
            sag = fault
    if sag is None:
        return f
    return f._replace(sag_time=sag.time, sag_voltage=sag.voltage, sag_duration=sag.duration)


def check_buildable(settings: Settings) -> None:
    """Build every record once, so that a setting refused here is refused before any run.

    Raises
    ------
    ConfigError
        Also if a name in ``cases`` is no registered speed law.
    """
    for case in settings.cases:
        if case not in names("speed_law"):
            raise ConfigError(f"cases: unknown speed law {case!r} (known: "
                              f"{', '.join(names('speed_law'))})")
    plant_params(settings)
    load_params(settings)
    sensor_params(settings)
    controller_params(settings)
    controller_tables(settings)
    simulation_params(settings)
    fault_params(settings)


def simulation_params(settings: Settings) -> SimulationParams:
    """The loop's rates and initial state (a locked shaft starts, and stays, at rest)."""
    s, c = settings.simulation, settings.control
    control_steps = int(math.floor(s.duration / c.control_period + 1e-9))
    log_period = recording_period(settings, control_steps * c.control_period)
    locked = settings.load.kind == "locked"
    return SimulationParams(
        period=c.control_period,
        intervals=max(1, math.ceil(c.control_period / plant_step(settings) - 1e-9)),
        control_steps=control_steps,
        log_period=log_period,
        rows=max(1, math.ceil(control_steps * c.control_period / log_period - 1e-9)),
        initial_angle_m=math.radians(s.initial_angle_deg),
        initial_speed_m=0.0 if locked else s.initial_speed_rpm * RPM_TO_RAD_S,
    )


def recording_period(settings: Settings, duration: float) -> float:
    """Seconds between logged samples over a run of ``duration`` (s).

    ``simulation.log_period``, or its smallest whole multiple that keeps the record (every
    signal of :data:`bldcsim.signals.COLUMNS`, 8 bytes a sample) within
    ``simulation.max_record_mb``: a long run is logged more sparsely instead of running out of
    memory.

    Raises
    ------
    ConfigError
        If ``simulation.max_record_mb`` is more than half of this machine's memory.
    """
    s = settings.simulation
    budget = s.max_record_mb * 1e6
    if budget > 0.5 * physical_memory_bytes():
        raise ConfigError(
            f"simulation.max_record_mb: {s.max_record_mb:g} MB is more than half of this "
            f"machine's memory ({physical_memory_bytes() / 1e6:.0f} MB)")
    max_samples = max(1, int(budget // (8 * len(COLUMNS))))
    factor = max(1, math.ceil(math.ceil(duration / s.log_period - 1e-9) / max_samples))
    return s.log_period * factor


def physical_memory_bytes() -> int:
    """This machine's physical memory, bytes."""
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
