"""The settings' schema: every section and field, its unit, bounds and cross-checks (SI units).

Reading and writing scenarios is :mod:`bldcsim.scenarios`'. Every user mistake is reported as
one :class:`ConfigError` line naming the setting (:func:`validation_error` translates pydantic's).
"""

from __future__ import annotations

import difflib
import math
import typing
import warnings
from itertools import pairwise
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)
from pydantic.fields import FieldInfo

from bldcsim import fault_kinds, loads
from bldcsim.motors.datasheet import star_equivalent

__all__ = [
    "ConfigError",
    "ControlSettings",
    "ControllerMotorSettings",
    "CurrentSettings",
    "FaultSettings",
    "InverterSettings",
    "MMRASSettings",
    "LoadSettings",
    "MotorSettings",
    "ObserverSettings",
    "PISettings",
    "PWMSettings",
    "ProtectionSettings",
    "RLSSettings",
    "ReferenceSettings",
    "SensorSettings",
    "Settings",
    "SimulationSettings",
    "StartupSettings",
    "VerdictSettings",
    "validation_error",
    "whole_ratio",
]


class ConfigError(ValueError):
    """A bad setting, scenario or file, as one line ``<dotted.setting>: <what is wrong>``."""


class _Section(BaseModel):
    """Base of every settings model: immutable, typed as in TOML, no unknown keys, finite."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False, strict=True)


class SettingsWarning(UserWarning):
    """Settings that run, but not as their user may expect (the command line shows each as
    one line)."""


class DatasheetWarning(SettingsWarning):
    """Datasheet values that disagree more than rounding explains (they name the fields)."""


class DatasheetSettings(_Section):
    """A motor as its maker's datasheet gives it (bldcsim.motors.datasheet converts it)."""

    terminal_resistance: float = Field(gt=0, description="resistance phase to phase R_tt [ohm]")
    terminal_inductance: float = Field(gt=0, description="inductance phase to phase L_tt [H]")
    speed_constant_rpm_per_v: float | None = Field(
        None, gt=0, description="speed constant k_n [rpm/V] (line-to-line EMF); sets Ke where "
        "given")
    torque_constant: float | None = Field(
        None, gt=0, description="torque constant k_M [N*m/A]; Ke = k_M/2 where k_n is not given")
    rotor_inertia: float = Field(gt=0, description="rotor inertia [kg*m^2]")
    pole_pairs: int = Field(ge=1, description="pole pairs")
    nominal_voltage: float | None = Field(None, gt=0, description="nominal voltage U [V]")
    no_load_speed_rpm: float | None = Field(None, gt=0, description="no-load speed n0 at U [rpm]")
    no_load_current: float | None = Field(
        None, ge=0, description="no-load current I0 [A]: friction torque k_M*I0")
    winding: Literal["star", "delta"] = Field(
        "star", description="winding connection (motor.winding); the terminal values are the "
        "equivalent star's either way, a delta's circulating current is paid from I0")
    friction: Literal["coulomb", "viscous"] = Field(
        "coulomb", description="the no-load current's torque k_M*I0 as Coulomb friction "
        "(motor.friction_torque) or as viscous damping at the no-load speed (motor.damping)")


class SaturationSettings(_Section):
    """How the plant's phase inductance saturates (:mod:`bldcsim.model.saturation`)."""

    kind: Literal["none", "current", "magnet"] = Field(
        "none", description="none: L - M at every current; current: each phase's inductance "
        "falls with its own |i| from knee_current to saturated_inductance at twice it; magnet: "
        "it depends on the current and the rotor angle, lower where the current's field adds "
        "to the magnet's (what an initial position detection reads)")
    knee_current: float | None = Field(
        None, gt=0, description="current: the knee [A], L - M up to it; magnet: the current "
        "I_k of the law L(i, theta) = (L - M)*(1 - inductance_swing*c(theta)*u/sqrt(1 + u^2)), "
        "u = i/I_k, c the cosine to the magnet's axis [A]")
    saturated_inductance: float | None = Field(
        None, gt=0, description="current: the phase inductance at and beyond twice "
        "knee_current [H], < inductance - mutual_inductance")
    inductance_swing: float | None = Field(
        None, gt=0, lt=1, description="magnet: the share by which the inductance of a phase "
        "on the magnet's axis falls (current along the magnet's field) or rises (against it) "
        "at currents far beyond knee_current [-]")


class MotorSettings(_Section):
    """BLDC machine parameters (Table 2 of the paper), or a datasheet's (``[motor.datasheet]``).

    Given a datasheet, the fields it determines (:data:`bldcsim.motors.datasheet.RESOLVED`) are
    converted from it, except those given beside it, which take precedence (a load's inertia
    added to the rotor's, a measured resistance).
    """

    datasheet: DatasheetSettings | None = Field(
        None, description="the maker's datasheet values, converted into the fields below")

    poles: int = Field(2, ge=2, description="number of poles P (even); pole pairs p = P/2")
    resistance: float = Field(0.4, gt=0, description="phase resistance R [ohm]")
    inductance: float = Field(0.013, gt=0, description="self inductance per phase L [H]")
    mutual_inductance: float = Field(
        0.0, ge=0, description="mutual inductance M [H], < L; the model uses L_s = L - M"
    )
    ke: float = Field(
        0.4,
        gt=0,
        description=(
            "phase back-EMF flat-top amplitude per mechanical rad/s Ke [V*s/rad]; torque with two "
            "phases on is 2*Ke*I; a datasheet line-to-line constant is 2*Ke"
        ),
    )
    inertia: float = Field(0.004, gt=0, description="rotor and load inertia J [kg*m^2]")
    damping: float = Field(0.002, ge=0, description="viscous friction B [N*m*s/rad]")
    friction_torque: float = Field(
        0.0, ge=0, description="Coulomb friction T_c [N*m]: it opposes a turning shaft, and "
        "holds one at rest as long as the torques on it stay within T_c")
    backemf: Literal["trapezoidal", "sinusoidal"] = Field(
        "trapezoidal", description="back-EMF shape"
    )
    flat_top_deg: float = Field(
        120.0, ge=0, lt=180, description="trapezoid flat-top width [electrical degrees]"
    )
    winding: Literal["star", "delta"] = Field(
        "star", description="how the windings are connected; a delta's electrical fields above "
        "are its equivalent star's (the terminals see no difference: R_tt = 2*resistance), "
        "backemf and flat_top_deg the shape of each winding's own EMF, and the zero-sequence "
        "EMF of the windings drives a current round the delta"
    )
    zero_sequence_inductance: float | None = Field(
        None, gt=0, description="inductance of the path round a delta winding [H], L + 2M of "
        "its windings; None: 3*(inductance - mutual_inductance), windings without mutual "
        "coupling (a datasheet's terminal values do not show it)"
    )
    rated_speed_rpm: float = Field(1500.0, gt=0, description="rated speed [rpm]")
    saturation: SaturationSettings = Field(
        SaturationSettings(), description="how the plant's phase inductance saturates (the "
        "controller's model never saturates)")

    @field_validator("poles")
    @classmethod
    def _poles_even(cls, poles: int) -> int:
        if poles % 2:
            raise ValueError(f"must be even (got {poles})")
        return poles

    @model_validator(mode="wrap")
    @classmethod
    def _from_datasheet(cls, data: Any, handler: Any) -> MotorSettings:
        """Fill the fields a datasheet determines from it (those not given beside it)."""
        motor = handler(data)
        if motor.datasheet is None or not isinstance(data, dict):
            return motor
        try:
            fields, disagreements = star_equivalent(
                motor.datasheet.model_dump(), motor.backemf, motor.flat_top_deg,
                motor.zero_sequence_inductance)
        except ValueError as error:
            raise ConfigError(str(error)) from None
        for key, value in fields.items():
            given = data.get(key)
            if isinstance(value, str):
                if given is not None and given != value:
                    disagreements.append(f"motor.{key} = {given!r} replaces the datasheet's "
                                         f"{value!r}")
            elif given is not None and not math.isclose(given, value, rel_tol=1e-9,
                                                         abs_tol=1e-15):
                disagreements.append(f"motor.{key} = {given:g} replaces the datasheet's "
                                     f"{value:.6g}")
        for message in disagreements:
            warnings.warn(message, DatasheetWarning, stacklevel=2)
        return handler(data | {k: v for k, v in fields.items() if k not in data})


class InverterSettings(_Section):
    """Three-phase voltage-source inverter."""

    dc_voltage: float = Field(300.0, gt=0, description="DC-link voltage Vdc [V]")
    dead_time: float = Field(0.0, ge=0, description="switch dead time [s], < control period")
    diode_drop: float = Field(0.0, ge=0, description="freewheeling diode's forward drop [V]")
    on_resistance: float = Field(0.0, ge=0, description="resistance of a conducting switch "
                                 "[ohm]")
    switch_energy: float = Field(
        0.0, ge=0, description="energy one switch loses in one turn-on or turn-off [J] at "
        "dc_voltage and switch_energy_current, in proportion to both otherwise; every "
        "switching counts, a soft one (onto its own conducting diode) too"
    )
    switch_energy_current: float | None = Field(
        None, gt=0, description="the current at which switch_energy is given [A]; needed with "
        "a switch_energy"
    )
    current_limit: float | None = Field(
        None, gt=0, description="cycle-by-cycle current limit [A]: once a phase current reaches "
        "it, every leg opens for the rest of the control period; None: no limit"
    )
    dc_capacitance: float | None = Field(
        None, gt=0, description="DC-link capacitance C [F]; None: a stiff link at dc_voltage"
    )
    supply_resistance: float = Field(
        0.1, gt=0, description="resistance of the supply feeding the link [ohm] (with "
        "dc_capacitance); the supply's voltage is dc_voltage"
    )
    supply_sinks_current: bool = Field(
        True, description="whether the supply takes current back (false: a diode rectifier "
        "or a battery that may not be charged, so braking charges the link)"
    )
    supply_sink_resistance: float | None = Field(
        None, gt=0, description="a supply that does not sink current still absorbs "
        "(v - dc_voltage)/R through this resistance above its voltage [ohm] (a bench "
        "supply's own load); None: nothing"
    )
    supply_sink_current_max: float | None = Field(
        None, gt=0, description="the most that sink absorbs [A]; None: no bound"
    )
    brake_resistance: float | None = Field(
        None, gt=0, description="brake chopper resistor [ohm], switched across the link above "
        "brake_voltage and off 2 % below it; None: no chopper"
    )
    brake_voltage: float | None = Field(
        None, gt=0, description="link voltage at which the chopper switches on [V]"
    )


class SensorSettings(_Section):
    """What the controller measures, and how badly."""

    current_noise: float = Field(0.0, ge=0, description="phase-current noise [A rms]")
    current_offset: float = Field(
        0.0, description="DC offset of the phase-a current sensor [A]"
    )
    voltage_noise: float = Field(0.0, ge=0, description="terminal-voltage noise [V rms]")
    position: Literal["encoder", "hall", "none"] = Field(
        "encoder", description="position sensor used in sensored mode"
    )
    hall_offset_deg: float = Field(
        0.0, gt=-60, lt=60, description="placement error of the Hall sensors [electrical "
        "degrees]; positive: they switch that much late in forward rotation"
    )
    seed: int = Field(0, ge=0, description="random seed of the sensor noise")


PART_SECTIONS: dict[str, type[BaseModel]] = {}
"""The settings models of the registered parts that declare one, by the parts' name, each
mounted at ``[control.<name>]``; written by :func:`bldcsim.control.parts.register` only."""


def part_settings_model(name: str) -> type[BaseModel] | None:
    """The settings model of the registered part(s) named ``name``, mounted at
    ``[control.<name>]``, or None if no part of that name takes settings of its own."""
    return PART_SECTIONS.get(name)


def load_settings_model(name: str) -> type[BaseModel] | None:
    """The settings model of the load kind named ``name``, mounted at ``[load.<name>]``, or
    None if no kind of that name takes settings of its own."""
    return next((kind.settings for kind in loads.kinds() if kind.name == name), None)


def _own_sections(data: dict, model: type[BaseModel], prefix: str, chosen: set,
                  model_of: Any, unknown: str) -> dict:
    """``data`` with each section beyond ``model``'s fields validated by ``model_of(key)``,
    and a chosen name's section filled with its model's defaults when left out.

    Raises
    ------
    ConfigError
        For a key beyond the fields that has no model (for a table, ``unknown`` with its
        ``{key!r}`` says why), or a value its model refuses.
    """
    sections = {key: value for key, value in data.items() if key not in model.model_fields}
    for name in chosen:
        if isinstance(name, str) and name not in model.model_fields and name not in sections \
                and model_of(name) is not None:
            sections[name] = {}
    for key, value in sections.items():
        section = model_of(key)
        if section is None and isinstance(value, dict):
            raise ConfigError(f"{prefix}.{key}: unknown section: " + unknown.format(key=key))
        if section is None:
            raise ConfigError(unknown_setting(f"{prefix}.{key}", key, model))
        if not isinstance(value, section):
            if not isinstance(value, dict):
                raise ConfigError(f"{prefix}.{key}: must be a table (got {show_value(value)})")
            try:
                value = section.model_validate(value)
            except ValidationError as exc:
                raise validation_error(exc, f"{prefix}.{key}") from None
        data = {**data, key: value}
    return data


class LoadSettings(_Section):
    """Load torque; positive torque brakes forward (positive) rotation.

    The kinds are the modules of :mod:`bldcsim.loads`. A kind that takes settings of its own
    beyond the fields below reads them from ``[load.<kind>]``, validated by its model and
    filled with its defaults when the scenario leaves it out.
    """

    model_config = ConfigDict(extra="allow")  # only the chosen kind's own section, see below

    kind: Literal[loads.names()] = Field(  # type: ignore[valid-type]
        "step", description="load profile; " + "; ".join(
            f"{kind.name}: {kind.description}" for kind in loads.kinds()))
    torque: float = Field(
        3.0,
        description=(
            "[N*m] constant: the torque; step: torque from `time` on; ramp: final torque; "
            "fan: torque at fan_speed_rpm"
        ),
    )
    initial_torque: float = Field(
        0.0, description="torque before the step / at the start of the ramp [N*m]"
    )
    time: float = Field(0.5, ge=0, description="step instant / ramp start [s]")
    ramp_duration: float = Field(0.1, gt=0, description="ramp duration [s]")
    fan_speed_rpm: float | None = Field(
        None, gt=0, description="speed at which a fan load reaches `torque` [rpm]; None: rated"
    )
    table_time: list[float] = Field([], description="kind table: breakpoint times [s]")
    table_torque: list[float] = Field([], description="kind table: torque at table_time [N*m]")

    @model_validator(mode="before")
    @classmethod
    def _kind_section(cls, data: Any) -> Any:
        """Validate ``[load.<kind>]`` by the chosen kind's settings model; any other unknown
        key is refused."""
        if not isinstance(data, dict):
            return data
        chosen = {data.get("kind", cls.model_fields["kind"].default)}
        return _own_sections(data, cls, "load", chosen, load_settings_model,
                             "no load kind named {key!r} takes settings of its own")


class ReferenceSettings(_Section):
    """Speed reference; negative speeds run in reverse."""

    kind: Literal["step", "ramp", "table"] = Field("step", description="reference profile")
    speed_rpm: float = Field(1500.0, description="final speed reference [rpm]")
    initial_speed_rpm: float = Field(
        0.0, description="reference before the step / at the start of the ramp [rpm]"
    )
    time: float = Field(0.0, ge=0, description="step instant / ramp start [s]")
    ramp_duration: float = Field(0.2, gt=0, description="ramp duration [s]")
    table_time: list[float] = Field([], description="kind table: breakpoint times [s]")
    table_speed_rpm: list[float] = Field(
        [], description="kind table: speed reference at table_time [rpm]"
    )


class PISettings(_Section):
    """PI speed controller; gains follow from the closed-loop bandwidth unless given."""

    bandwidth: float = Field(50.0, gt=0, description="closed-loop natural frequency w_n [rad/s]")
    damping: float = Field(1.0, gt=0, description="closed-loop damping ratio zeta [-]")
    kp: float | None = Field(
        None, ge=0, description="proportional gain [N*m*s/rad]; None: 2*zeta*w_n*J - B"
    )
    ki: float | None = Field(None, ge=0, description="integral gain [N*m/rad]; None: w_n^2*J")


class MMRASSettings(_Section):
    """MMRAS speed controller, MIT rule (paper §IV; its adaptation laws corrected: (Theory,
    "The MMRAS speed law"))."""

    natural_frequency: float | None = Field(
        None, gt=0, description="reference-model natural frequency w_n [rad/s]; None: the "
        "largest for which the model's peak acceleration needs 70 % of torque_limit with the "
        "controller's J and the size of the speed step"
    )
    damping: float = Field(1.0, gt=0, description="reference-model damping ratio zeta [-]")
    gamma1: float = Field(30.0, ge=0, description="adaptation gain of theta1 (normalised) [-]; "
                          "on a position sensor at most what its speed's delay allows")
    gamma2: float = Field(0.2, ge=0, description="adaptation gain of theta2 [-]")
    theta1_initial: float = Field(0.0, description="initial theta1 [N*m*s/rad]")
    theta2_initial: float = Field(1.0, ge=0, description="initial theta2 [N*m*s/rad]")
    theta2_min: float = Field(0.0, ge=0, description="lower bound of theta2 [N*m*s/rad]")
    theta2_max: float = Field(3.0, gt=0, description="upper bound of theta2 [N*m*s/rad]; on "
                              "a position sensor, and theta2_initial with it, at most what its "
                              "speed's delay allows")
    load_feedforward: bool = Field(
        False, description="add the estimated load torque to the torque reference"
    )


PLANT_ONLY_MOTOR_FIELDS = ("saturation", "datasheet",
                           "zero_sequence_inductance")
"""Fields of [motor] the controller's model has no say in: its inductance never saturates, it
models no current round a delta, and it takes the motor's fields as resolved, not its
datasheet."""


class _MotorModel(_Section):
    """Base of :class:`ControllerMotorSettings`: a partial override of [motor]."""

    def resolve(self, motor: MotorSettings) -> MotorSettings:
        """The plant's motor with this model's given fields put in its place, validated as a
        motor.

        Raises
        ------
        ConfigError
            Naming the ``control.motor`` field that makes the result no valid motor.
        """
        try:
            return MotorSettings.model_validate(
                motor.model_dump(exclude={"datasheet"}) | self.model_dump(exclude_none=True))
        except ValidationError as exc:
            raise validation_error(exc, prefix="control.motor") from None


def _constrained(info: FieldInfo) -> Any:
    """A field's type with its bounds, to be made optional."""
    return Annotated[info.annotation, *info.metadata] if info.metadata else info.annotation


ControllerMotorSettings = create_model(
    "ControllerMotorSettings",
    __base__=_MotorModel,
    __doc__="""The controller's own model of the motor; each field left out takes the [motor] value.

    Its fields are those of :class:`MotorSettings` (bar :data:`PLANT_ONLY_MOTOR_FIELDS`), with
    the same bounds, each optional. A study can so give the controller wrong parameters, e.g.
    ``motor.inertia = 0.008`` with ``control.motor.inertia = 0.004``.
    """,
    **{name: (_constrained(info) | None, Field(None, description=info.description))
       for name, info in MotorSettings.model_fields.items()
       if name not in PLANT_ONLY_MOTOR_FIELDS},
)


class RLSSettings(_Section):
    """Recursive least squares of B/J, 1/J and T_L/J (paper eqs. 22-25, and (Theory,
    "Inertia and damping by RLS"))."""

    enabled: bool = Field(True, description="estimate inertia, damping and load by RLS")
    forgetting: float = Field(1.0, gt=0.9, le=1.0, description="forgetting factor lambda [-]")
    filter_time_constant: float = Field(
        3e-3, gt=0, description="low-pass filter of regressor and output [s]"
    )
    start_emf_fraction: float = Field(
        0.1, gt=0, lt=1, description="updates start once |e| exceeds this share of rated |e| [-]"
    )
    settle_band: float = Field(
        0.01, gt=0, description="inertia and damping freeze once the speed estimate, "
        "low-passed over settle_time/2, is within this relative band of its reference [-]"
    )
    settle_time: float = Field(0.02, gt=0, description="... for this long [s]")
    output_noise: float | None = Field(
        None, gt=0, description="standard deviation of the acceleration y = dw/dt the RLS fits "
        "[rad/s^2]; it weighs the data against the prior; None: 2 % of torque_limit/J"
    )
    load_random_walk: float = Field(
        1e3, ge=0, description="covariance added to the T_L/J estimate per speed period "
        "after the freeze [(rad/s^2)^2]"
    )


class ZeroCrossingSettings(_Section):
    """Back-EMF zero-crossing detection (control.position = "zero_crossing", and the crossing
    detector of "integration")."""

    reference: Literal["virtual_neutral", "half_dc"] = Field(
        "virtual_neutral", description="what the floating terminal is compared with: "
        "'virtual_neutral', the mean of the three terminal voltages over each period (a "
        "resistor star), or 'half_dc', half the DC link, the terminal sampled at the middle "
        "of the PWM on-time (the control instant; no sample while the pair is off)"
    )
    filter_time_constant: float = Field(
        0.0, ge=0, description="RC low-pass on each terminal voltage [s]; its lag is taken off "
        "the crossing's time; 0: none"
    )
    blanking_deg: float = Field(
        15.0, ge=0, lt=30, description="after each commutation the comparator is not read for "
        "this electrical angle, while the outgoing phase's diode clamps its terminal "
        "(demagnetisation) [deg]"
    )
    confirm_samples: int = Field(
        2, ge=1, description="consecutive samples past zero that confirm a crossing (a digital "
        "filter) [-]"
    )
    desync_crossings: int = Field(
        6, ge=1, description="this many crossings in a row that were missed, or already past "
        "zero when the blanking ended (a diode clamp read as the crossing), are a loss of "
        "synchronism [-]"
    )


class ObserverSettings(_Section):
    """Sliding-mode back-EMF observer (eq. 18, sign corrected), position, speed, load observer.

    Gains follow from ``bandwidth`` (w_o), ``damping`` (zeta) and ``boundary_layer`` (Phi):
    k1 = 2*zeta*w_o*Phi, k3 = -w_o^2*L_s*Phi; or are given directly as ``k1`` and ``k3``.
    Left out, w_o and Phi are derived from the motor and the control period (Theory,
    "Choosing the observer gains").
    """

    voltage_source: Literal["terminal", "switch_states"] = Field(
        "terminal",
        description="observer input voltage: measured terminal voltages, or rebuilt from the "
        "switch states (the floating phase is then unknown and one EMF direction unobservable)",
    )
    bandwidth: float | None = Field(
        None, gt=0, description="observer bandwidth w_o [rad/s]; None: 0.2/control_period"
    )
    damping: float = Field(1.0, gt=0, description="observer damping zeta [-]")
    boundary_layer: float | None = Field(
        None, gt=0, description="sat() boundary layer Phi [A]; None: from Vdc, Tc, L and the "
        "reaching condition"
    )
    k1: float | None = Field(None, gt=0, description="current-error gain k1 [A/s]")
    k3: float | None = Field(None, lt=0, description="EMF gain k3 [V/s], negative")
    speed_pole: float = Field(
        500.0, gt=0, description="triple pole p_o of the angle-driven speed / load-torque "
        "observer [rad/s]"
    )
    speed_weight: float = Field(
        1.0, ge=0.3, description="the paper's weighting factor K, scaling the speed observer's "
        "angle-correction gain l1 [-]; the observer is unstable below 1/9, >= 0.3 keeps a margin"
    )
    identify_inductance: bool = Field(
        True, description="identify the inductance of the observer's model from the "
        "measurements during the start-up's alignment, whose off-time then alternates the "
        "vector and its opposite for a torque-free ripple, instead of trusting control.motor's "
        "L - M"
    )
    rls: RLSSettings = Field(RLSSettings(), description="inertia and damping estimation")
    zero_crossing: ZeroCrossingSettings = Field(
        ZeroCrossingSettings(), description="the zero_crossing position source"
    )


class StartupSettings(_Section):
    """Start-up from standstill: two-step alignment, then go, then hand over to the observer."""

    align_time: float | None = Field(
        None, gt=0, description="total alignment time [s]; None: from J and the alignment "
        "stiffness"
    )
    align_current: float | None = Field(
        None, gt=0, description="alignment current [A]; None: 3/4 of the torque limit's current"
    )
    handover_emf_fraction: float = Field(
        0.1, gt=0, lt=1, description="hand over once the low-passed |e| exceeds this share of "
        "rated |e| [-] ..."
    )
    handover_hold_time: float = Field(1e-3, gt=0, description="... for this long [s]")
    go_torque_fraction: float = Field(
        1.0, gt=0, le=1, description="torque reference while going, share of torque_limit [-]"
    )
    acceleration_rpm_per_s: float | None = Field(
        None, gt=0, description="a crossing-based source (zero_crossing) commutates the parked "
        "rotor from rest on, at the torque of this acceleration, until it hands over [rpm/s]; "
        "None: half of what the go torque leaves over the load at t = 0 and the friction at "
        "the hand-over speed, on the controller's J"
    )
    handover_crossings: int = Field(
        6, ge=1, description="a crossing-based source is handed over to once it has seen this "
        "many crossings in a row where it expected them [-]"
    )
    timeout: float | None = Field(
        None, gt=0, description="an attempt that has not handed over after this long is begun "
        "again from the alignment [s]; None: 3 times the alignment time plus the time to the "
        "hand-over speed at the go torque (from rest: the hand-over crossings at the start's "
        "acceleration)"
    )
    retries: int = Field(
        2, ge=0, description="attempts begun again after a timeout; then the drive trips "
        "(legs off, protection = 2) [-]"
    )
    method: Literal["align", "ipd"] = Field(
        "align", description="how the first start finds the rotor: align, park it with two "
        "alignment steps; ipd, read its angle from the inductance the magnet saturates "
        "(pulses in ipd_directions directions) and go from there without moving it first "
        "(a retry, or a start after a hand-back, aligns)"
    )
    ipd_directions: Literal[6, 12] = Field(
        12, description="directions the initial position detection pulses (ipd) [-]"
    )
    ipd_current: float | None = Field(
        None, gt=0, description="current each detection pulse rises to on the unsaturated "
        "model [A]; None: the alignment current"
    )


class PWMSettings(_Section):
    """The six-step stage's PWM (control.commutation = "six_step")."""

    frequency: float = Field(
        20e3, gt=0, description="PWM frequency [Hz]; the stage runs once per PWM period, so "
        "control.control_period must be 1/frequency"
    )
    mode: Literal["high_side", "low_side", "complementary"] = Field(
        "high_side", description="high_side: chop the upper switch, the lower one on; "
        "low_side: chop the lower one; complementary: chop the upper one and turn its "
        "leg's lower switch on in the off-time (synchronous rectification, with the "
        "inverter's dead time)"
    )
    advance_deg: float = Field(
        0.0, gt=-60.0, lt=60.0, description="commutation timing advance [electrical degrees], "
        "within a sector's 60"
    )


class CurrentSettings(_Section):
    """The six-step stage's PI on the conducting pair's current."""

    bandwidth: float | None = Field(
        None, gt=0, description="closed-loop bandwidth [rad/s]; None: 2*pi*frequency/20"
    )
    kp: float | None = Field(None, ge=0, description="proportional gain [V/A]; None: "
                             "2*L_s*bandwidth (the pair's pole cancelled)")
    ki: float | None = Field(None, ge=0, description="integral gain [V/(A*s)]; None: "
                             "2*R*bandwidth")


class EscSettings(_Section):
    """The ESC stage's own behaviour (control.commutation = "esc"): how it turns the throttle
    into a duty. Every default is neutral: the duty is the throttle, unclamped, unlimited."""

    min_duty: float = Field(
        0.0, ge=0, lt=1, description="duty at the smallest non-zero throttle [share]; the duty "
        "rises linearly from it to 1 at full_scale_throttle (a zero throttle opens the legs)"
    )
    full_scale_throttle: float = Field(
        1.0, gt=0, description="throttle at which the duty's line reaches 1 [share]; above 1 "
        "the duty stays below 1 at full throttle"
    )
    startup_duty: float = Field(
        0.0, ge=0, le=1, description="least duty during the start [share], for the first "
        "startup_commutations commutations"
    )
    startup_duty_max: float = Field(
        1.0, gt=0, le=1, description="greatest duty during the start [share]"
    )
    startup_commutations: int = Field(
        30, ge=0, description="commutations since the throttle was last 0 that count as the start"
    )
    slew_startup: float | None = Field(
        None, gt=0, description="duty slew limit during the start [share/s], while fewer than "
        "slew_startup_commutations commutations have passed or the duty is below "
        "slew_startup_duty; None: no limit"
    )
    slew_startup_commutations: int = Field(
        150, ge=0, description="commutations since the throttle was last 0 under the start's "
        "slew limit"
    )
    slew_startup_duty: float = Field(
        0.075, ge=0, le=1, description="duty below which the start's slew limit applies "
        "[share]"
    )
    slew_low_speed: float | None = Field(
        None, gt=0, description="duty slew limit below slew_high_speed_from_erpm [share/s]; "
        "None: no limit"
    )
    slew_high_speed: float | None = Field(
        None, gt=0, description="duty slew limit from slew_high_speed_from_erpm on [share/s]; "
        "None: no limit"
    )
    slew_high_speed_from_erpm: float = Field(
        40000.0, gt=0, description="electrical speed from which the high-speed slew limit "
        "applies [electrical rpm]"
    )
    duty_cap_low_erpm: float | None = Field(
        None, gt=0, description="the low-speed duty cap: at and below this electrical speed "
        "the duty is at most duty_cap_min [electrical rpm]; None: no cap"
    )
    duty_cap_high_erpm: float | None = Field(
        None, gt=0, description="electrical speed from which the cap is 1; it rises linearly "
        "in between [electrical rpm]"
    )
    duty_cap_min: float = Field(
        0.2, gt=0, le=1, description="the low-speed cap at and below duty_cap_low_erpm [share]"
    )
    auto_advance_deg: list[float] | None = Field(
        None, min_length=2, max_length=2, description="[advance at auto_advance_duty[0], at "
        "auto_advance_duty[1]] [electrical degrees], linear in the duty between, held beyond; "
        "None: control.pwm.advance_deg"
    )
    auto_advance_duty: list[float] = Field(
        [0.05, 1.0], min_length=2, max_length=2, description="the duties of auto_advance_deg "
        "[share]"
    )
    current_limit: float | None = Field(
        None, gt=0, description="bus current the limiter holds the duty's ceiling to [A]; "
        "None: no limiter"
    )
    current_limit_kp: float = Field(
        1.0, ge=0, description="the limiter's proportional gain: the ceiling falls this fast "
        "per ampere over the limit [share/(s*A)]"
    )
    current_limit_kd: float = Field(
        0.0, ge=0, description="the limiter's derivative gain: the ceiling falls this much "
        "per ampere the current rose since the last update [share/A]"
    )
    current_limit_rate: float = Field(
        5.0, gt=0, description="fastest change of the ceiling [share/s]"
    )
    current_limit_period: float = Field(
        1e-3, gt=0, description="update period of the limiter [s]"
    )
    current_filter_samples: int = Field(
        1, ge=1, le=256, description="the limiter's current is the mean of this many of its "
        "periods' bus-current readings (a moving average)"
    )

    @model_validator(mode="after")
    def _ranges(self) -> EscSettings:
        if self.startup_duty > self.startup_duty_max:
            raise ConfigError(
                f"control.esc.startup_duty: must be <= control.esc.startup_duty_max (got "
                f"{self.startup_duty:g} vs {self.startup_duty_max:g})")
        if (self.duty_cap_low_erpm is None) != (self.duty_cap_high_erpm is None):
            missing = ("control.esc.duty_cap_high_erpm" if self.duty_cap_high_erpm is None
                       else "control.esc.duty_cap_low_erpm")
            raise ConfigError(f"{missing}: control.esc.duty_cap_low_erpm and "
                              "duty_cap_high_erpm go together; give both")
        if self.duty_cap_low_erpm is not None and not (
                self.duty_cap_low_erpm < self.duty_cap_high_erpm):
            raise ConfigError(
                f"control.esc.duty_cap_high_erpm: must be > duty_cap_low_erpm (got "
                f"{self.duty_cap_high_erpm:g} vs {self.duty_cap_low_erpm:g})")
        low, high = self.auto_advance_duty
        if not 0.0 <= low < high <= 1.0:
            raise ConfigError(f"control.esc.auto_advance_duty: must be two duties in [0, 1], "
                              f"the first below the second (got {low:g}, {high:g})")
        for value in self.auto_advance_deg or ():
            if not -60.0 < value < 60.0:
                raise ConfigError(f"control.esc.auto_advance_deg: each advance must lie "
                                  f"within (-60, 60) electrical degrees (got {value:g})")
        return self


class ComparatorSettings(_Section):
    """The ESC's comparator front end and the firmware that reads it (control.position =
    "comparator"). Intervals are commutation intervals, one sector (60 electrical degrees):
    at n electrical rpm an interval lasts 10/n s."""

    time_constant: float = Field(
        0.0, ge=0, description="RC time constant of each terminal's divider to the comparator "
        "[s]; 0: none"
    )
    hysteresis: float = Field(
        0.0, ge=0, description="the comparator's hysteresis band, full width [V]; 0: none"
    )
    noise: float = Field(0.0, ge=0, description="the comparator's input noise [V rms]")
    noise_bandwidth: float = Field(
        100e3, gt=0, description="the input noise's first-order bandwidth [Hz]; keep it below "
        "half the rate of the plant's intervals (simulation.step)"
    )
    blanking: float = Field(
        0.5, ge=0, lt=1, description="an edge within this share of the commutation interval "
        "after the last crossing is ignored (interrupt mode) [share]"
    )
    filter_reads: list[int] = Field(
        [0, 0], min_length=2, max_length=2, description="re-reads of the comparator that must "
        "all show the new level for an edge to count, at the commutation intervals "
        "filter_intervals[0] and [1], linear between and held beyond; 0: none"
    )
    filter_intervals: list[float] = Field(
        [50e-6, 250e-6], min_length=2, max_length=2, description="the mean commutation "
        "intervals of filter_reads [s]"
    )
    filter_read_time: float = Field(
        0.1e-6, gt=0, description="the time one re-read takes [s]"
    )
    switching_edges: bool = Field(
        True, description="the comparator's input rings at every switching of the inverter, "
        "as on a real board, so that its edge interrupt fires at the first switching past "
        "the blanking where it shows the awaited level (interrupt mode); false: only its "
        "input's own edges count"
    )
    polling_reads: int = Field(
        2, ge=0, description="polling mode: a crossing needs more than this many reads of the "
        "new level"
    )
    polling_reads_start: int = Field(
        4, ge=0, description="polling_reads while fewer than 5 crossings have passed since "
        "the (re)start"
    )
    polling_reject_reads: int = Field(
        2, ge=0, description="polling mode: more than this many reads of the old level since "
        "the last crossing start the count of new-level reads again"
    )
    polling_until_interval: float = Field(
        1e-3, gt=0, description="polling mode ends once the commutation interval is below "
        "this [s]"
    )
    polling_from_interval: float | None = Field(
        None, gt=0, description="the drive returns to polling once the mean commutation "
        "interval is above this [s] (with polling_crossings set, never); None: 1.25 times "
        "polling_until_interval"
    )
    polling_crossings: int | None = Field(
        None, ge=0, description="polling mode ends after more than this many crossings, "
        "whatever the interval, and never returns; None: by polling_until_interval"
    )
    timeout: float = Field(
        22.5e-3, gt=0, description="no crossing this long after the last one (or the last "
        "forced commutation): a commutation is forced [s]"
    )
    desync_change: float | None = Field(
        0.5, gt=0, description="loss of synchronism: the mean commutation interval changed by "
        "more than this share of itself within one electrical turn [share]; None: not watched"
    )
    desync_below_interval: float = Field(
        1e-3, gt=0, description="the loss of synchronism is watched while the mean commutation "
        "interval is below this [s]"
    )
    desync_after_crossings: int = Field(
        10, ge=0, description="the loss of synchronism is watched once more than this many "
        "crossings have passed since the (re)start"
    )
    stuck_timeouts: list[int] | None = Field(
        None, min_length=2, max_length=2, description="the stuck-rotor cut-out: more forced "
        "commutations (timeouts) than [below stuck_throttle, at and above it] since the count "
        "last started again cut the drive (every leg open) until the throttle returns to 0; "
        "None: no cut-out"
    )
    stuck_throttle: float = Field(
        0.0, ge=0, le=1, description="the throttle below which stuck_timeouts[0] applies "
        "[share]"
    )
    stuck_clear_crossings: list[int] = Field(
        [1000, 1000], min_length=2, max_length=2, description="the count of timeouts starts "
        "again after more crossings than [below stuck_clear_throttle, at and above it] since "
        "the last timeout or restart, and at a throttle of 0"
    )
    stuck_clear_throttle: float = Field(
        0.0, ge=0, le=1, description="the throttle below which stuck_clear_crossings[0] "
        "applies [share]"
    )

    @model_validator(mode="after")
    def _ranges(self) -> ComparatorSettings:
        low, high = self.filter_intervals
        if not 0.0 < low < high:
            raise ConfigError(f"control.comparator.filter_intervals: must be two intervals, "
                              f"the first below the second (got {low:g}, {high:g})")
        if min(self.filter_reads) < 0:
            raise ConfigError(f"control.comparator.filter_reads: must be >= 0 (got "
                              f"{self.filter_reads})")
        for name in ("stuck_timeouts", "stuck_clear_crossings"):
            counts = getattr(self, name)
            if counts is not None and min(counts) < 0:
                raise ConfigError(f"control.comparator.{name}: must be >= 0 (got {counts})")
        if (self.polling_from_interval is not None
                and self.polling_from_interval < self.polling_until_interval):
            raise ConfigError(
                f"control.comparator.polling_from_interval: must be >= polling_until_interval "
                f"(got {self.polling_from_interval:g} vs {self.polling_until_interval:g})")
        return self


class ThrottleSettings(_Section):
    """The throttle commanded to a throttle drive (control.speed_controller = "throttle"),
    piecewise constant: value[k] from time[k] on, 0 before time[0]."""

    time: list[float] = Field([0.0], description="instants the throttle changes [s]")
    value: list[float] = Field([0.0], description="the throttle from each instant on [share, "
                               "0..1]; 0 opens the legs")

    @model_validator(mode="after")
    def _profile(self) -> ThrottleSettings:
        if len(self.time) != len(self.value) or not self.time:
            raise ConfigError(f"throttle.value: needs one value per throttle.time (got "
                              f"{len(self.value)} values for {len(self.time)} times)")
        for k, (t, v) in enumerate(zip(self.time, self.value, strict=True)):
            if not (math.isfinite(t) and t >= 0.0):
                raise ConfigError(f"throttle.time: entry {k} must be a time >= 0 (got {t:g})")
            if not 0.0 <= v <= 1.0:
                raise ConfigError(f"throttle.value: entry {k} must lie in [0, 1] (got {v:g})")
            if k and t < self.time[k - 1]:
                raise ConfigError(f"throttle.time: must not decrease (entry {k}, {t:g} s, "
                                  f"after {self.time[k - 1]:g} s)")
        return self


class CSettings(_Section):
    """Controller parts written in C (control.speed_controller = 'c', control.commutation =
    'c'), against the header bldcsim/include/bldcsim_controller.h: a C file that bldcsim
    compiles, or a prebuilt shared library, defining the entry points of each part in C. A
    relative path in a scenario file is taken from that file's folder."""

    source: str | None = Field(
        None, description="the controller's C file, compiled with the system C compiler and "
        "cached by content; give this or library"
    )
    library: str | None = Field(
        None, description="a prebuilt shared library of the controller instead of source"
    )
    parameters: list[float] = Field(
        [], description="numbers handed to the controller's bldcsim_init, in this order [-]"
    )
    compiler: str | None = Field(
        None, description="the C compiler's command (it may carry flags); None: $CC, else cc"
    )
    flags: list[str] = Field(["-O2"], description="flags the source is compiled with")


PWM_PERIOD_STAGES = ("six_step", "external_duty", "esc")
"""Commutation stages that run once per PWM period: their control period defaults to it."""


class ControlSettings(_Section):
    """Drive controller: DTC torque loop and outer speed loop.

    Besides the sections below, ``[control.<name>]`` holds the settings of a registered part
    named ``name`` that declares a settings model of its own (a part from outside bldcsim:
    "Adding a part"); it is validated by that model, and a chosen part's section is filled with
    its defaults when the scenario leaves it out.
    """

    model_config = ConfigDict(extra="allow")  # only the registered parts' sections, see below

    @model_validator(mode="before")
    @classmethod
    def _part_sections(cls, data: Any) -> Any:
        """Validate each ``[control.<name>]`` beyond the fields by its part's settings model;
        any other unknown key is refused."""
        if not isinstance(data, dict):
            return data
        chosen = {data.get(key) for key in ("commutation", "position", "speed_controller",
                                            "shaft_estimator")}
        return _own_sections(data, cls, "control", chosen, part_settings_model,
                             "no registered part named {key!r} takes settings (a part of your "
                             "own: import its module first, bldcsim --parts MODULE)")

    @model_validator(mode="before")
    @classmethod
    def _pwm_period_by_default(cls, data: Any) -> Any:
        """An unset control period of a stage in :data:`PWM_PERIOD_STAGES` is one PWM period."""
        if (isinstance(data, dict) and "control_period" not in data
                and data.get("commutation") in PWM_PERIOD_STAGES):
            pwm = data.get("pwm", {})
            frequency = pwm.get("frequency") if isinstance(pwm, dict) else getattr(
                pwm, "frequency", None)
            frequency = PWMSettings.model_fields["frequency"].default if frequency is None \
                else frequency
            if isinstance(frequency, int | float) and not isinstance(frequency, bool) \
                    and frequency > 0:
                data = {**data, "control_period": 1.0 / frequency}
        return data

    sensorless: bool = Field(
        False, description="estimate position instead of measuring it: the position source is "
        "then 'smo' unless control.position says otherwise"
    )
    position: str | None = Field(
        None, description="position source: 'sensor' (sensors.position), 'smo' (the sliding-mode "
        "EMF observer), 'zero_crossing' (back-EMF zero crossings, six-step only), "
        "'integration' (the EMF integrated from each crossing, six-step only), 'comparator' "
        "(an ESC's comparator front end, control.comparator; ESC only), 'c' (the position "
        "the C commutation stage senses itself) or a registered one; None: 'smo' if "
        "sensorless, else 'sensor'"
    )
    commutation: str = Field(
        "dtc", description="commutation stage: 'dtc' (torque hysteresis and Table I), "
        "'six_step' (120-degree conduction, PWM), 'esc' (a throttle-commanded six-step ESC, "
        "control.esc), 'external' / 'external_duty' (a Python "
        "controller's vectors / six-step duty: bldcsim.simulate(controller=) or bldcsim.env), "
        "'c' (a stage written in C, control.c) or a registered one"
    )
    speed_controller: str = Field(
        "pi", description="speed law: 'pi', 'mmras', 'throttle' (no speed loop: the ESC stage "
        "follows [throttle]), 'external' (a Python controller: "
        "bldcsim.simulate(controller=) or bldcsim.env), 'c' (a C controller, control.c) or a "
        "registered one"
    )
    shaft_estimator: str | None = Field(
        None, description="shaft estimator of a sensorless drive: 'rls', 'none' (the nominal J "
        "and B throughout) or a registered one; None: 'rls' if observer.rls.enabled, else "
        "'none'"
    )
    control_period: float = Field(
        20e-6, gt=0, description="control period Tc [s]; unset: one PWM period "
        "(1/control.pwm.frequency) for a stage that runs once per PWM period ('six_step', "
        "'external_duty', 'esc'), else 20 µs"
    )
    speed_period: float = Field(1e-3, gt=0, description="speed-loop period [s]")
    torque_band: float = Field(0.1, ge=0, description="torque hysteresis half-band h [N*m]")
    torque_limit: float = Field(8.0, gt=0, description="torque reference limit [N*m]")
    anti_windup: bool = Field(True, description="conditional-integration anti-windup")
    pi: PISettings = Field(PISettings(), description="PI speed controller")
    mmras: MMRASSettings = Field(MMRASSettings(), description="MMRAS speed controller")
    motor: ControllerMotorSettings = Field(
        ControllerMotorSettings(), description="the controller's model of the motor"
    )
    pwm: PWMSettings = Field(PWMSettings(), description="six-step PWM")
    current: CurrentSettings = Field(CurrentSettings(), description="six-step current loop")
    esc: EscSettings = Field(EscSettings(), description="the ESC stage's throttle to duty")
    comparator: ComparatorSettings = Field(
        ComparatorSettings(), description="the comparator front end and its firmware "
        "(control.position = 'comparator')"
    )
    c: CSettings = Field(CSettings(), description="a speed law written in C "
                         "(control.speed_controller = 'c')")


class SimulationSettings(_Section):
    """Time grid and initial state."""

    duration: float = Field(1.0, gt=0, description="simulated time [s]")
    step: float | None = Field(
        None, gt=0, description="longest plant interval [s]; unset: the control period (1 us "
        "for a saturating motor). The plant also stops at every switching edge, dead-time end, "
        "diode current zero, EMF corner and logged instant"
    )
    log_period: float = Field(
        20e-6, gt=0, description="recording period [s]; lengthened for a run whose record "
        "would exceed max_record_mb (see bldcsim.build.recording_period)"
    )
    max_record_mb: float = Field(
        100.0, gt=0, description="largest record kept in memory [MB]: a longer run is logged "
        "at the smallest multiple of log_period that keeps its record within this"
    )
    initial_angle_deg: float = Field(0.0, description="initial rotor angle [mechanical degrees]")
    initial_speed_rpm: float = Field(0.0, description="initial rotor speed [rpm]")


class ProtectionSettings(_Section):
    """The drive's own protections: they see measurements only, like the rest of the controller."""

    trip_current: float | None = Field(
        None, gt=0, description="latched over-current trip [A]: a measured phase current above "
        "it opens every leg for good; None: no trip"
    )
    overvoltage: float | None = Field(
        None, gt=0, description="latched over-voltage trip [V]: a measured DC-link voltage "
        "above it opens every leg for good; None: no trip"
    )
    loss_of_sync: bool = Field(
        True, description="sensorless: detect a loss of synchronism of the running drive (the "
        "torque estimate falls short of the torque reference by 0.3 torque_limit, or the speed "
        "estimate is 20 % away from the EMF speed, low-passed, for sync_detection_time), "
        "coast with the legs off, then catch the rotor from its EMF or start up again"
    )
    sync_detection_time: float | None = Field(
        None, gt=0, description="how long an inconsistency must last to be a loss of "
        "synchronism [s]; None: 250/observer.speed_pole (0.5 s)"
    )
    sync_retries: int = Field(
        2, ge=0, description="restarts after a loss of synchronism; the next one trips the "
        "drive (legs off, protection = 4) [-]"
    )


class FaultSettings(_Section):
    """One injected fault, from ``time`` on (taken at the next control instant). The kinds
    are the modules of :mod:`bldcsim.fault_kinds`; each needs some of the fields below and
    takes no other."""

    kind: Literal[fault_kinds.names()] = Field(  # type: ignore[valid-type]
        description="; ".join(f"{kind.name}: {kind.description}"
                              for kind in fault_kinds.kinds()))
    time: float = Field(ge=0, description="when the fault appears [s]")
    leg: Literal["a", "b", "c"] | None = Field(None, description="the inverter's leg")
    switch: Literal["upper", "lower"] | None = Field(None, description="the leg's switch")
    phase: Literal["a", "b", "c"] | None = Field(None, description="the phase")
    sensor: int | None = Field(None, ge=1, le=3, description="the Hall sensor: 1, 2, 3")
    level: int | None = Field(None, ge=0, le=1, description="the level a sensor reads")
    value: float | None = Field(
        None, description="a sensor's error: a gain factor [-] or an offset [A], by the kind")
    voltage: float | None = Field(None, ge=0, description="the supply's final voltage [V]")
    duration: float | None = Field(None, ge=0, description="a ramp's time [s]")

    @model_validator(mode="after")
    def _fields_of_the_kind(self) -> FaultSettings:
        needed = fault_kinds.find(self.kind).fields
        for name in needed:
            if getattr(self, name) is None:
                raise ValueError(f"kind {self.kind!r} needs `{name}`")
        for name in set(type(self).model_fields) - set(needed) - {"kind", "time"}:
            if getattr(self, name) is not None:
                raise ValueError(f"kind {self.kind!r} takes no `{name}` (it takes: "
                                 f"{', '.join(needed)})")
        return self


class VerdictSettings(_Section):
    """How a run's verdict judges tracking (see bldcsim.analysis.verdict)."""

    speed_tolerance_pct: float = Field(
        1.0, gt=0, description="band of the real speed around a held reference [% of it]"
    )
    settling_time: float | None = Field(
        None, gt=0, description="time after each change of the reference or the load (or a "
        "hand-over) before the band applies [s]; None: J*|dw|/T_max + the speed law's settling "
        "time + 0.02 s"
    )


class Settings(_Section):
    """A complete scenario."""

    name: str = Field("custom", description="scenario name")
    cases: list[str] = Field(
        [], description="speed laws to run and compare, one case each (pi, mmras or a "
        "registered one); empty: control.speed_controller alone"
    )
    motor: MotorSettings = Field(MotorSettings(), description="machine")
    inverter: InverterSettings = Field(InverterSettings(), description="inverter")
    sensors: SensorSettings = Field(SensorSettings(), description="measurements")
    load: LoadSettings = Field(LoadSettings(), description="load torque")
    reference: ReferenceSettings = Field(ReferenceSettings(), description="speed reference")
    throttle: ThrottleSettings = Field(ThrottleSettings(), description="throttle command "
                                       "(control.speed_controller = 'throttle')")
    control: ControlSettings = Field(ControlSettings(), description="controller")
    observer: ObserverSettings = Field(ObserverSettings(), description="sensorless estimation")
    startup: StartupSettings = Field(StartupSettings(), description="sensorless start-up")
    simulation: SimulationSettings = Field(SimulationSettings(), description="time grid")
    protection: ProtectionSettings = Field(ProtectionSettings(), description="protections")
    faults: list[FaultSettings] = Field([], description="injected faults ([[faults]] tables)")
    verdict: VerdictSettings = Field(VerdictSettings(), description="how a run is judged")

    @model_validator(mode="after")
    def _cross_checks(self) -> Settings:
        ctl, sim = self.control, self.simulation
        whole_ratio(
            ctl.speed_period, ctl.control_period, "control.speed_period", "control.control_period"
        )
        _require(
            sim.log_period <= sim.duration,
            "simulation.log_period",
            "<= simulation.duration (a record needs samples)",
            sim.log_period,
            sim.duration,
        )
        _require(
            sim.duration >= ctl.speed_period,
            "simulation.duration",
            ">= control.speed_period",
            sim.duration,
            ctl.speed_period,
        )
        _require(
            self.inverter.dead_time < ctl.control_period,
            "inverter.dead_time",
            "< control.control_period",
            self.inverter.dead_time,
            ctl.control_period,
        )
        self._check_dc_link()
        if self.inverter.switch_energy > 0.0 and self.inverter.switch_energy_current is None:
            raise ConfigError("inverter.switch_energy_current: needed with an "
                              "inverter.switch_energy (the current the energy is given at)")
        motor = self.motor
        _require(
            motor.mutual_inductance < motor.inductance,
            "motor.mutual_inductance",
            "< motor.inductance",
            motor.mutual_inductance,
            motor.inductance,
        )
        _check_saturation(motor)
        mm = ctl.mmras
        if not mm.theta2_min <= mm.theta2_initial <= mm.theta2_max:
            raise ConfigError(
                f"control.mmras.theta2_initial: must lie within [theta2_min, theta2_max] "
                f"(got {mm.theta2_initial:g} vs [{mm.theta2_min:g}, {mm.theta2_max:g}])"
            )
        if (self.observer.k1 is None) != (self.observer.k3 is None):
            missing = "observer.k3" if self.observer.k3 is None else "observer.k1"
            raise ConfigError(f"{missing}: observer.k1 and observer.k3 go together; give both")
        nominal = ctl.motor.resolve(motor)
        _require(
            nominal.mutual_inductance < nominal.inductance,
            "control.motor.mutual_inductance",
            "< control.motor.inductance",
            nominal.mutual_inductance,
            nominal.inductance,
        )
        load, ref = self.load, self.reference
        kind = loads.find(load.kind)
        problem = kind.problem(load)
        if problem is not None:
            raise ConfigError(problem)
        _check_table("load", kind.uses_table, load.table_time, "table_torque", load.table_torque)
        _check_table("reference", ref.kind == "table", ref.table_time, "table_speed_rpm",
                     ref.table_speed_rpm)
        return self


    def _check_dc_link(self) -> None:
        """The chopper's settings go together and with a capacitance; thresholds above the
        supply."""
        inv = self.inverter
        if (inv.brake_resistance is None) != (inv.brake_voltage is None):
            missing = ("inverter.brake_voltage" if inv.brake_voltage is None
                       else "inverter.brake_resistance")
            raise ConfigError(f"{missing}: inverter.brake_resistance and inverter.brake_voltage "
                              "go together; give both")
        for name, value in (("inverter.brake_voltage", inv.brake_voltage),
                            ("protection.overvoltage", self.protection.overvoltage)):
            if value is not None:
                _require(value > inv.dc_voltage, name, "> inverter.dc_voltage", value,
                         inv.dc_voltage)
        if inv.supply_sink_resistance is None and inv.supply_sink_current_max is not None:
            raise ConfigError("inverter.supply_sink_current_max: bounds the sink of "
                              "inverter.supply_sink_resistance; give that too")
        if inv.supply_sink_resistance is not None and inv.supply_sinks_current:
            raise ConfigError("inverter.supply_sink_resistance: a supply that sinks current "
                              "(inverter.supply_sinks_current = true) needs no sink; set "
                              "supply_sinks_current = false")
        if inv.dc_capacitance is None and inv.supply_sink_resistance is not None:
            raise ConfigError("inverter.supply_sink_resistance: a supply's sink needs "
                              "inverter.dc_capacitance (a stiff link never rises)")
        if inv.dc_capacitance is None:
            if inv.brake_resistance is not None:
                raise ConfigError("inverter.brake_resistance: a brake chopper needs "
                                  "inverter.dc_capacitance (a stiff link never rises)")
            return


SATURATION_FIELDS = {"none": (), "current": ("knee_current", "saturated_inductance"),
                     "magnet": ("knee_current", "inductance_swing")}
"""The settings of [motor.saturation] each kind takes, all of them needed."""


def _check_saturation(motor: MotorSettings) -> None:
    """Each kind of saturation has its settings and no other; a saturating plant has a star
    winding; the saturated inductance lies below the unsaturated ``L - M``."""
    if motor.zero_sequence_inductance is not None and motor.winding != "delta":
        raise ConfigError("motor.zero_sequence_inductance: only a delta winding "
                          "(motor.winding = 'delta') has a path round it")
    saturation = motor.saturation
    needed = SATURATION_FIELDS[saturation.kind]
    for name in ("knee_current", "saturated_inductance", "inductance_swing"):
        given = getattr(saturation, name) is not None
        if given and name not in needed:
            raise ConfigError(f"motor.saturation.{name}: not a setting of motor.saturation.kind "
                              f"= {saturation.kind!r}")
        if not given and name in needed:
            raise ConfigError(f"motor.saturation.{name}: needed with motor.saturation.kind = "
                              f"{saturation.kind!r}")
    if saturation.kind != "none" and motor.winding == "delta":
        raise ConfigError("motor.saturation.kind: the saturation is modelled for a star "
                          "winding only (motor.winding = 'delta')")
    if saturation.saturated_inductance is not None:
        _require(saturation.saturated_inductance < motor.inductance - motor.mutual_inductance,
                 "motor.saturation.saturated_inductance",
                 "< motor.inductance - motor.mutual_inductance",
                 saturation.saturated_inductance, motor.inductance - motor.mutual_inductance)


LINK_RESOLUTION = 10
"""Plant intervals at least to the DC link's fastest time constant."""


SATURATING_STEP = 1e-6
"""s, the longest plant interval of a saturating plant when ``simulation.step`` is unset."""


def plant_step(settings: Settings) -> float:
    """The plant's longest interval, s.

    ``simulation.step``; unset, the control period, or :data:`SATURATING_STEP` for a plant
    whose inductance saturates (it holds each phase's ``L_s`` over an interval: first order in
    it). At most 1/:data:`LINK_RESOLUTION` of the DC link's fastest time constant ``C·R``
    (supply or chopper resistance), over which the plant holds the link voltage.
    """
    step = settings.simulation.step
    if step is None:
        step = settings.control.control_period
        if settings.motor.saturation.kind != "none":
            step = min(step, SATURATING_STEP)
    inv = settings.inverter
    if inv.dc_capacitance is not None:
        fastest = inv.dc_capacitance * min(inv.supply_resistance,
                                           inv.brake_resistance or math.inf)
        step = min(step, fastest / LINK_RESOLUTION)
    return step


def whole_ratio(a: float, b: float, name: str, b_name: str) -> int:
    """Return ``a / b`` as a whole number, or raise if it is not one.

    Parameters
    ----------
    a, b : float
        Positive periods, ``a`` supposed to be a multiple of ``b``.
    name, b_name : str
        Dotted setting names of ``a`` and ``b``, for the message.

    Returns
    -------
    int
        ``round(a / b)`` (at least 1).

    Raises
    ------
    ConfigError
        If ``a / b`` is not within a relative 1e-9 of a positive integer.
    """
    ratio = a / b
    n = round(ratio)
    if n < 1 or not math.isclose(ratio, n, rel_tol=1e-9):
        raise ConfigError(
            f"{name}: must be a whole number of {b_name} ({a:g} / {b:g} = {ratio:.3g})"
        )
    return n


def _require(ok: bool, name: str, relation: str, a: float, b: float) -> None:
    """Raise ``<name>: must be <relation> (got a vs b)`` unless ``ok``."""
    if not ok:
        raise ConfigError(f"{name}: must be {relation} (got {a:g} vs {b:g})")


def _check_table(
    section: str, used: bool, times: list[float], values_name: str, values: list[float]
) -> None:
    """Check a piecewise-linear table: equal lengths, >= 2 points if ``used`` (its section's
    kind reads it), increasing times."""
    if len(values) != len(times):
        raise ConfigError(
            f"{section}.{values_name}: must have as many entries as {section}.table_time "
            f"(got {len(values)} vs {len(times)})"
        )
    if used and len(times) < 2:
        raise ConfigError(
            f"{section}.table_time: kind 'table' needs at least 2 points (got {len(times)})"
        )
    if any(t1 <= t0 for t0, t1 in pairwise(times)):
        raise ConfigError(
            f"{section}.table_time: must be strictly increasing (got {show_value(times)})")


def _sections_of(model: type[BaseModel]) -> Any:
    """The function that gives the model of a section of ``model`` beyond its fields (a
    registered part's under ``[control]``, a load kind's under ``[load]``), or None."""
    return {ControlSettings: part_settings_model, LoadSettings: load_settings_model}.get(model)


def is_setting(model: type[BaseModel], key: str) -> bool:
    """Whether ``key`` is a setting or section of ``model`` (a registered part's section of
    :class:`ControlSettings` and a load kind's of :class:`LoadSettings` included)."""
    sections = _sections_of(model)
    return key in model.model_fields or (sections is not None and sections(key) is not None)


def sub_model(model: type[BaseModel], key: str) -> type[BaseModel] | None:
    """Return the section model of field ``key`` of ``model`` (an optional one too, or a
    registered part's section of :class:`ControlSettings`), or None for a plain value."""
    if key not in model.model_fields:
        sections = _sections_of(model)
        return sections(key) if sections is not None else None
    annotation = model.model_fields[key].annotation
    for candidate in (annotation, *typing.get_args(annotation)):
        if isinstance(candidate, type) and issubclass(candidate, BaseModel):
            return candidate
    return None


def unknown_setting(name: str, key: str, model: type[BaseModel] | None) -> str:
    """Message for an unknown setting, with the closest known name of ``model`` if any."""
    close = difflib.get_close_matches(key, list(model.model_fields) if model else [], n=1)
    return f"{name}: unknown setting" + (f" (did you mean {close[0]!r}?)" if close else "")


def show_value(value: object) -> str:
    """Short repr of an offending value."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


_SHORT = {
    "greater_than": "must be > {gt:g}",
    "greater_than_equal": "must be >= {ge:g}",
    "less_than": "must be < {lt:g}",
    "less_than_equal": "must be <= {le:g}",
    "model_type": "must be a table",
}


def validation_error(exc: ValidationError, prefix: str = "") -> ConfigError:
    """Translate the first pydantic error into a one-line :class:`ConfigError`; ``prefix`` is
    the dotted section the validated model sits at."""
    err = exc.errors()[0]
    ctx = err.get("ctx", {})
    cause = ctx.get("error")
    if isinstance(cause, ConfigError):
        return cause
    loc = tuple(prefix.split(".") if prefix else ()) + tuple(str(part) for part in err["loc"])
    name = ".".join(loc) or "settings"
    if err["type"] == "extra_forbidden":
        model: type[BaseModel] | None = Settings
        for key in loc[:-1]:
            model = sub_model(model, key) if model else None
        return ConfigError(unknown_setting(name, loc[-1], model))
    if isinstance(cause, ValueError):
        return ConfigError(f"{name}: {cause}")
    short = _SHORT.get(err["type"])
    what = short.format(**ctx) if short else err["msg"].replace("Input should be", "must be")
    return ConfigError(f"{name}: {what} (got {show_value(err.get('input'))})")
