"""The controller's parts: their kinds, each kind's compiled signature, and the registry.

The controller is composed of parts chosen by settings (Theory, "The controller's parts"):

- a **commutation stage** (``control.commutation``) turns the angle and the torque reference
  into leg commands;
- a **position source** (``control.position``) gives the angle, speed and sense of rotation
  from the measurements;
- a **speed law** (``control.speed_controller``) turns the speed error into a torque reference;
- a **shaft estimator** (``control.shaft_estimator``) identifies J and B for the speed law and
  the sensorless source's speed observer.

A part is one module: its parameter record (a ``NamedTuple``, the part's identity to the
compiler), the design rules that build that record from the settings, a state factory, and
compiled (``@njit``) functions of its kind's signature, below. It is made known by one call of
:func:`register`. The controller calls a part through the dispatch functions of this module
(:func:`speed_law_step` …, generated from the signatures' table :data:`DISPATCH`), which the
compiler resolves from the type of the parameter record while it compiles the loop: each
combination of parts compiles once, is cached, and costs no dispatch at run time (a
combination with a part from outside the package is not saved to the disk cache:
:func:`bldcsim.jit_cache.keep_foreign_types_off_disk`). Run uncompiled
(``NUMBA_DISABLE_JIT=1``) they look the part up instead.

Signatures (``signals`` is the drive's signal array, :class:`bldcsim.signals.Signal`, which a
part may write its own signals into; speeds are mechanical rad/s, angles electrical rad):

- commutation: ``step(params, state, theta_e, speed, meas, torque_ref, legs_out,
  later_legs_out, timer) -> (vector, sector, torque_est, first_edge, second_edge,
  third_edge)`` from
  the angle to commutate on, the position source's speed (mechanical rad/s, NaN while
  unknown) and the measurements (:class:`bldcsim.signals.Measurements`): leg commands
  ``+1/−1/0`` for the period's start into ``legs_out`` (3,), and, for a stage that modulates
  or commutates within the period, those from each edge on into the rows of
  ``later_legs_out`` (3, 3); the edges are shares of the control period, ``0 ≤ first ≤ second
  ≤ third ≤ 1``, 1.0 for none (a centre-aligned PWM period is on, off, on; a commutation at
  its instant adds an edge). ``timer`` is the commutation timer (:mod:`bldcsim.control.timer`)
  that a source armed; a stage that does not complete it leaves it alone.
- position: ``estimate(params, tables, state, k, meas, last_legs, aligning, mode, direction,
  signals, timer) -> PositionEstimate`` at control instant ``k`` from the measurements ``meas``
  (:class:`bldcsim.signals.Measurements`) and the legs commanded for the last period's end
  (after its last edge: for a six-step PWM period, on, off, on, the pair's on-time; a
  commutation within the period included);
  ``aligning`` says that the start-up's open-loop alignment drives the motor now (a source may
  identify the machine then), ``mode`` and ``direction`` are the drive's mode and commanded
  sense (:mod:`bldcsim.signals`), ``timer`` the commutation timer, which a source that
  commutates on an edge within the period arms (:mod:`bldcsim.control.timer`; any other
  leaves it alone). A source that needs no start-up (``sensorless=False``) needs
  nothing more; a sensorless one also gives ``correct(params, state, estimate, torque_est,
  inertia, damping, handover_speed) -> (speed, emf_speed)`` after the commutation,
  ``start(params, state, theta_e, speed)`` at a hand-over, ``stop(params, state)`` at a
  hand-back, ``catch(params, tables, state, sense, speed) -> theta_e`` for a coasting rotor and
  ``locked(params, state, direction) -> bool``, whether its speed can be trusted for the
  identification of the shaft (and, for a source started from rest, whether the start-up may
  hand over); it may give ``lost(params, state) -> int``, nonzero once it has seen the
  synchronism lost itself (a ``SYNC_LOSS_*`` code of :mod:`bldcsim.control.loss_of_sync`:
  missed zero crossings, or none in pattern), which the drive then treats as the loss-of-sync
  detection's finding.
- speed law: ``step(params, state, speed_ref, speed_est, load_est, inertia, damping,
  torque_min, torque_max, period, signals) -> torque_ref`` at each speed-loop instant, within
  the range the commutation stage can produce (``±`` the torque limit, or, for a stage that
  cannot brake, from 0 in the sense of rotation), and
  ``reset(params, state, speed, signals)`` whenever the drive (re)starts with a known speed.
- shaft estimator (run by a sensorless drive): ``update(params, state, speed, speed_angle,
  torque_mean, speed_ref, speed_smooth, emf, locked)`` at each speed-loop instant while
  running, from the period's mean EMF speed, its mean speed from the estimated angle's
  progress and its mean torque estimate, the reference, the speed observer's estimate, ``|ê|``
  and whether the observer is locked; ``estimates(params, state) -> (inertia, damping,
  identified, scale)``: the J and B of the drive's model, in which its torque estimate drives
  the shaft (used once ``identified``, the nominal J and B before), and the factor that makes
  them the motor's own (reported); ``restart(params, state)`` after a hand-back to the
  start-up.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from numba.extending import overload
from pydantic import BaseModel

from bldcsim.config import (
    PART_SECTIONS,
    ConfigError,
    ControlSettings,
    Settings,
    sub_model,
)
from bldcsim.inlining import INLINE

KINDS = {"commutation": "control.commutation", "position": "control.position",
         "speed_law": "control.speed_controller", "shaft": "control.shaft_estimator"}
"""The setting that chooses each kind of part."""
KIND_NAMES = {"commutation": "commutation stage", "position": "position source",
              "speed_law": "speed law", "shaft": "shaft estimator"}


class PositionEstimate(NamedTuple):
    """What a position source knows at a control instant."""

    theta_e: float  # electrical rad, the angle to commutate on
    speed: float  # mechanical rad/s, signed; NaN while unknown
    sense: float  # +1 / −1 the way the rotor turns, 0 unknown
    valid: bool  # the angle and speed can be used
    emf: float  # V, the back-EMF magnitude the source sees (NaN for a position sensor)
    speed_emf: float  # mechanical rad/s, the speed seen from the EMF alone (NaN without)
    speed_emf_magnitude: float  # its magnitude, also while the sense is unknown
    load_torque: float  # N·m, the source's load-torque estimate (NaN without)


@dataclass(frozen=True)
class Part:
    """One registered part.

    Attributes
    ----------
    kind : str
        ``"commutation"``, ``"position"`` or ``"speed_law"``.
    name : str
        The value of the setting that chooses it.
    params_type : type
        Its parameter record; the compiler picks the part's functions by it.
    build : callable
        ``build(settings, motor) -> params``: the design rules, from the validated settings and
        the controller's nominal motor; raises :class:`~bldcsim.config.ConfigError`.
    new_state : callable
        ``new_state(params, signals) -> state`` at power-up; it may write the part's first
        signals into ``signals``.
    functions : dict
        The compiled functions of the kind's signature, by name (``step``, ``reset`` …).
    sensorless : bool
        For a position source: it needs the start-up (no position at standstill).
    startup : str
        For a sensorless source, how the start-up runs it up to speed: ``"go"`` holds the
        first sector's torque vector until the source sees enough EMF to take over in mid-flight
        (the paper's), ``"from_rest"`` starts the source on the parked rotor, which it commutates
        from then on, and hands over once it is ``locked`` (crossing detectors).
    brakes : callable, optional
        For a commutation stage: ``brakes(params) -> bool``, whether it can produce a torque
        against the rotation (without it: it can).
    settling_time : callable, optional
        For a speed law: ``settling_time(params, inertia, damping, tolerance_pct) -> s``, how
        long its closed loop takes to settle into the tolerance on that shaft; the verdict
        allows that time after each change. Without it ``verdict.settling_time`` must be set.
    allocates : bool
        Its compiled functions create arrays, so the loop must keep numba's reference counting
        (slower); bldcsim's own parts create none. A part from outside bldcsim is taken to.
    front_end : callable, optional
        For a position source that reads a measurement front end of its own instead of a
        position sensor: ``front_end(settings) -> sensor``, the record the engine's
        measurements are taken through (:mod:`bldcsim.model.sensors`), or None for none (the
        source reads the terminal voltages and currents only); such a source is
        sensorless in the settings' sense (``control.sensorless = true``) and starts the motor
        itself (``sensorless`` False: the drive runs no start-up for it).
    samples_terminals : callable, optional
        For a position source or a commutation stage: ``samples_terminals(settings) -> bool``,
        whether the drive
        reads the terminal voltages sampled at the control instants too (the measurements'
        ``terminal_samples``; they cost the loop a plant evaluation a period). Without it: no.
    timed_commutation : bool
        For a position source: a commutation stage may commutate at the instant it predicts
        from the source's angle and speed, within the control period (a sensor's edge, a
        crossing's 30°), as a drive's commutation timer does; without it the stage commutates
        at the control instants (a source that decides the commutation from what it reads at
        each instant, as the EMF's integral does).
    compare_on : tuple of str
        For a sensorless position source: the commutation stages ``bldcsim compare`` scores it
        on, as the methods ``<name>`` (on the first) and ``<name>_<stage>`` (on the others);
        empty: not compared.
    settings : type, optional
        The part's settings: a pydantic model (each field with its bounds, default and
        description), read from the scenario's section ``[control.<name>]`` and validated with
        the rest of the scenario (a wrong value is one line naming ``control.<name>.<field>``).
        ``build`` reads them with :meth:`settings_in`. Parts of one name share the section, so
        they declare the same model; a shipped part declares the model of its section in
        :class:`~bldcsim.config.ControlSettings` (``control.pi`` …).
    commanded_sense : callable, optional
        For a speed law that commands a sense of rotation rather than a speed (a throttle):
        ``commanded_sense(settings) -> [(start, stop, sense), …]``, the intervals (s) in which
        it drives the rotor in ``sense`` (±1); the verdict checks that the rotor turns so.
    """

    kind: str
    name: str
    params_type: type
    build: Callable[..., Any]
    new_state: Callable[..., Any]
    functions: dict
    sensorless: bool = False
    startup: str = "go"
    brakes: Callable[..., bool] | None = None
    settling_time: Callable[..., float] | None = None
    allocates: bool = False
    front_end: Callable[..., Any] | None = None
    samples_terminals: Callable[..., bool] | None = None
    timed_commutation: bool = False
    compare_on: tuple[str, ...] = ()
    settings: type[BaseModel] | None = None
    commanded_sense: Callable[..., list[tuple[float, float, float]]] | None = None

    def settings_in(self, settings: Settings) -> BaseModel:
        """This part's settings in the scenario ``settings`` (section ``[control.<name>]``,
        which the validated settings hold for every part they choose, with the model's
        defaults where the scenario left it out).

        Raises
        ------
        ValueError
            If the part declares no settings, or the scenario does not choose it.
        """
        section = getattr(settings.control, self.name, None) if self.settings else None
        if section is None:
            raise ValueError(f"{self.kind} {self.name!r}: no settings of its own in a scenario "
                             "that does not choose it, or it declares none")
        return section

    @property
    def builtin(self) -> bool:
        """Part of bldcsim itself (its compiled combinations may be cached on disk)."""
        return self.params_type.__module__.startswith("bldcsim.")

    @property
    def counts_references(self) -> bool:
        """The loop that runs it needs numba's reference counting: it may create arrays."""
        return self.allocates or not self.builtin


REQUIRED = {
    "commutation": ("step",),
    "position": ("estimate",),
    "speed_law": ("step", "reset"),
    "shaft": ("update", "estimates", "restart"),
}
SENSORLESS_REQUIRED = ("correct", "start", "stop", "catch", "locked")
STARTUPS = ("go", "from_rest")

class PartRegistry:
    """Parts known by their kind and name, and by their parameter record's type.

    :data:`PARTS` is the one the drive is composed from: bldcsim's shipped parts, and any
    registered since (the module functions :func:`register`, :func:`find` … are its methods).
    Another registry holds parts of its own and nothing else; only the default's parts'
    settings are sections of the scenario (``sections``).

    Parameters
    ----------
    sections : dict, optional
        Where a registered part's settings model is recorded by its name
        (:data:`bldcsim.config.PART_SECTIONS` for the default).
    """

    def __init__(self, sections: dict[str, type[BaseModel]] | None = None) -> None:
        self._by_name: dict[tuple[str, str], Part] = {}
        self._by_type: dict[type, Part] = {}
        self._sections = sections

    def register(self, part: Part) -> Part:
        """Make a part known by its kind and name; return it.

        Raises
        ------
        ValueError
            If the kind is unknown, a function of its signature is missing, or the name or the
            parameter record is already taken by another part (a part defined again, by the
            same name with a record of the same name and module, replaces its first
            definition).
        """
        if part.startup not in STARTUPS:
            raise ValueError(f"{part.kind} {part.name!r}: startup {part.startup!r} is not one "
                             f"of {', '.join(STARTUPS)}")
        if part.kind not in KINDS:
            raise ValueError(f"unknown kind of part {part.kind!r} (one of {', '.join(KINDS)})")
        needed = REQUIRED[part.kind] + (SENSORLESS_REQUIRED if part.sensorless else ())
        missing = [name for name in needed if name not in part.functions]
        if missing:
            raise ValueError(f"{part.kind} {part.name!r} lacks {', '.join(missing)}")
        if part.settings is not None:
            self._check_section(part)
        if part.compare_on and not (part.kind == "position" and part.sensorless):
            raise ValueError(f"{part.kind} {part.name!r}: only a sensorless position source is "
                             "compared (compare_on)")
        for key, table in (((part.kind, part.name), self._by_name),
                           (part.params_type, self._by_type)):
            known = table.get(key)
            if known is not None and not _same_definition(known, part):
                raise ValueError(f"{part.kind} {part.name!r}: {key!r} is already registered")
        self._by_name[(part.kind, part.name)] = part
        self._by_type[part.params_type] = part
        if part.settings is not None and self._sections is not None:
            self._sections[part.name] = part.settings
        return part

    def _check_section(self, part: Part) -> None:
        """A part's settings model may take the section ``[control.<name>]``: not one of
        bldcsim's own settings (unless it is that section's model) nor another model's of the
        same name."""
        if not (isinstance(part.settings, type) and issubclass(part.settings, BaseModel)):
            raise ValueError(f"{part.kind} {part.name!r}: settings must be a pydantic model "
                             "class")
        if part.name in ControlSettings.model_fields \
                and sub_model(ControlSettings, part.name) is not part.settings:
            raise ValueError(f"{part.kind} {part.name!r}: control.{part.name} is one of "
                             "bldcsim's own settings; name the part otherwise")
        for (kind, name), known in self._by_name.items():
            if name == part.name and kind != part.kind and known.settings is not None \
                    and known.settings is not part.settings:
                raise ValueError(f"{part.kind} {part.name!r}: control.{part.name} already "
                                 f"holds the settings of the {KIND_NAMES[kind]} {name!r}, "
                                 "another model")

    def find(self, kind: str, name: str) -> Part:
        """The part of ``kind`` registered as ``name``.

        Raises
        ------
        ConfigError
            Naming the setting and the known parts, if there is none.
        """
        part = self._by_name.get((kind, name))
        if part is None:
            raise ConfigError(f"{KINDS[kind]}: unknown {KIND_NAMES[kind]} {name!r} (known: "
                              f"{', '.join(self.names(kind))})")
        return part

    def names(self, kind: str) -> list[str]:
        """The registered parts of ``kind``."""
        return sorted(n for k, n in self._by_name if k == kind)

    def registered(self, kind: str) -> list[Part]:
        """The registered parts of ``kind``, in the order they were registered."""
        return [part for (k, _), part in self._by_name.items() if k == kind]

    def part_of(self, params) -> Part:
        """The part whose parameter record ``params`` is."""
        return self._by_type[type(params)]

    def part_of_record_type(self, numba_type) -> Part | None:
        """At compile time: the part whose parameter record has the numba type
        ``numba_type``."""
        return self._by_type.get(getattr(numba_type, "instance_class", None))


def _same_definition(known: Part, part: Part) -> bool:
    """The same part defined again (its module run once more, as a notebook cell is)."""
    def where(p: Part) -> tuple[str, str, str, str]:
        return (p.kind, p.name, p.params_type.__module__, p.params_type.__qualname__)
    return where(known) == where(part)


PARTS = PartRegistry(PART_SECTIONS)
"""The registry the drive is composed from."""
register, find, names, registered = PARTS.register, PARTS.find, PARTS.names, PARTS.registered
part_of, part_of_record_type = PARTS.part_of, PARTS.part_of_record_type


def controller_parts(settings: Settings) -> dict[str, str]:
    """The parts the settings choose, by kind.

    ``control.position`` left out is ``"smo"`` for a sensorless drive, ``"sensor"`` else;
    ``control.shaft_estimator`` left out is ``"rls"`` unless ``observer.rls.enabled`` is off.
    """
    c = settings.control
    position = c.position or ("smo" if c.sensorless else "sensor")
    shaft = c.shaft_estimator or ("rls" if settings.observer.rls.enabled else "none")
    return {"commutation": c.commutation, "position": position,
            "speed_law": c.speed_controller, "shaft": shaft}


def _compiled(numba_type, function: str):
    """At compile time: the part function ``function`` for the numba type of the record."""
    part = part_of_record_type(numba_type)
    return None if part is None else part.functions.get(function)


# The dispatch functions, one per function of a kind's signature (above), generated from
# DISPATCH by _dispatcher. Each is plain Python (used without compilation) that looks the part
# up, and has an overload that the compiler resolves from the parameter record's type.

DISPATCH = {
    "commutation_step": ("step", "params, state, theta_e, speed, meas, torque_ref, legs_out, "
                                 "later_legs_out, timer"),
    "position_estimate": ("estimate", "params, tables, state, k, meas, last_legs, aligning, "
                                      "mode, direction, signals, timer"),
    "position_correct": ("correct", "params, state, estimate, torque_est, inertia, damping, "
                                    "handover_speed"),
    "position_start": ("start", "params, state, theta_e, speed"),
    "position_stop": ("stop", "params, state"),
    "position_catch": ("catch", "params, tables, state, sense, speed"),
    "position_locked": ("locked", "params, state, direction"),
    "position_lost": ("lost", "params, state"),
    "speed_law_step": ("step", "params, state, speed_ref, speed_est, load_est, inertia, "
                               "damping, torque_min, torque_max, period, signals"),
    "speed_law_reset": ("reset", "params, state, speed, signals"),
    "shaft_update": ("update", "params, state, speed, speed_angle, torque_mean, speed_ref, "
                               "speed_smooth, emf, locked"),
    "shaft_estimates": ("estimates", "params, state"),
    "shaft_restart": ("restart", "params, state"),
}
"""Each dispatch function by name: the part's function it calls, and their arguments (the
kind's signature, the record ``params`` first)."""

OPTIONAL = {"lost": 0}
"""The functions a part may leave out, and what their call gives then."""

_TEMPLATE = """\
def {name}({arguments}):
    found = part_of(params).functions.get({function!r})
    if found is None and {optional!r}:
        return {missing!r}
    return found({arguments})


def implementation(compiled):
    def impl({arguments}):
        return compiled({arguments})
    return impl


def constant({arguments}):
    return {missing!r}


def typer({arguments}):
    compiled = compiled_of(params, {function!r})
    if compiled is not None:
        return implementation(compiled)
    if {optional!r} and part_of_record_type(params) is not None:
        return constant
    return None
"""


def _dispatcher(name: str) -> Callable[..., Any]:
    """The dispatch function ``name`` of :data:`DISPATCH`, with its overload.

    numba matches an overload's typing function and its implementation to the overloaded
    function by their arguments' names, so the three are generated from the signature's own
    names (from this module's table only).
    """
    function, arguments = DISPATCH[name]
    namespace: dict[str, Any] = {"part_of": part_of, "compiled_of": _compiled,
                                 "part_of_record_type": part_of_record_type}
    source = _TEMPLATE.format(name=name, arguments=arguments, function=function,
                              missing=OPTIONAL.get(function), optional=function in OPTIONAL)
    exec(compile(source, f"<bldcsim dispatch {name}>", "exec"), namespace)  # noqa: S102
    dispatch = namespace[name]
    dispatch.__module__ = __name__
    dispatch.__doc__ = f"The part's ``{function}({arguments})``, found by the record's type."
    overload(dispatch, inline=INLINE)(namespace["typer"])
    return dispatch


commutation_step = _dispatcher("commutation_step")
position_estimate = _dispatcher("position_estimate")
position_correct = _dispatcher("position_correct")
position_start = _dispatcher("position_start")
position_stop = _dispatcher("position_stop")
position_catch = _dispatcher("position_catch")
position_locked = _dispatcher("position_locked")
position_lost = _dispatcher("position_lost")
speed_law_step = _dispatcher("speed_law_step")
speed_law_reset = _dispatcher("speed_law_reset")
shaft_update = _dispatcher("shaft_update")
shaft_estimates = _dispatcher("shaft_estimates")
shaft_restart = _dispatcher("shaft_restart")


def is_sensorless(params) -> bool:
    """Whether the position source of this record needs the start-up (plain Python)."""
    return part_of(params).sensorless
