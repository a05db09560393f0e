"""Turn validated settings into the numeric records of :mod:`bldcsim.params`."""

import math
import os

import numpy as np

from bldcsim import fault_kinds, loads
from bldcsim.config import ConfigError, MotorSettings, Settings, plant_step, whole_ratio
from bldcsim.control import catalog  # noqa: F401  registers the parts bldcsim ships
from bldcsim.control.emf_position import angle_table, identity_angle_table
from bldcsim.control.motor_model import (
    inductance_s,
    shape_kind,
)
from bldcsim.control.parts import controller_parts, find, names
from bldcsim.control.supervisor_design import loss_of_sync_params, startup_params
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.model.faults import FaultParams, no_faults
from bldcsim.model.saturation import SATURATION_KINDS
from bldcsim.model.sensors import POSITION_SENSORS, HallSensors
from bldcsim.model.winding import DeltaWinding, StarWinding
from bldcsim.params import (
    REFERENCE_KINDS,
    ControllerParams,
    ControllerTables,
    LoadParams,
    MotorParams,
    PlantParams,
    ReferenceParams,
    SensorParams,
    SimulationParams,
)
from bldcsim.signals import COLUMNS, RPM_TO_RAD_S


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
        shaft_locked=loads.find(settings.load.kind).locks_shaft,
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
    """The load torque profile (:func:`bldcsim.loads.load_params`)."""
    return loads.load_params(settings.load, settings.motor.rated_speed_rpm)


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




def fault_params(settings: Settings) -> FaultParams:
    """The injected faults' activation times and values, each entry written by its kind
    (:mod:`bldcsim.fault_kinds`) in the order of their times: where a kind repeats for the
    same switch, phase or sensor, the earliest entry counts."""
    record = no_faults()
    for fault in sorted(settings.faults, key=lambda entry: entry.time):
        record = fault_kinds.find(fault.kind).write(fault, record)
    return record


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
    locked = loads.find(settings.load.kind).locks_shaft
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
