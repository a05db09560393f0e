"""The verdict of a run: did the drive do its job?

Analysis on the record (Theory, "Analysis on the record"): judged from the plant's truth logged
beside the controller's view, never from what the controller believes. In order of precedence:

``diverged``
    The simulation stopped early: a state became non-finite or the speed estimate ran away.
``tripped``
    One of the drive's own protections latched (``protection`` column), named with its time; or
    the ESC's stuck-rotor protection cut the drive (``cut_outs`` column, the comparator source's
    cut-out after repeated timeouts), named with its time and the rotor's mean speed over the
    :data:`BEFORE_CUT_S` before it.
``start_failed``
    The rotor never reached half of the first non-zero held reference in its sense (half of the
    speed the motor can reach there, where the reference is beyond it:
    :mod:`bldcsim.analysis.reach`), or a sensorless start-up never handed over to the observer,
    or the start-up supervision gave up; for a speed law that commands a sense of rotation
    instead of a speed (a throttle, which drives forward), the rotor turned that way in none of
    its held commands (below), or the wrong way before it ever did.
``not_tracking``
    In some held stretch of the reference (below), after its settling allowance, the real speed
    left the band ``±verdict.speed_tolerance_pct`` % of the reference (the reason names the
    reachable speed where the reference lies beyond it); or the run ends before the allowance
    of its last stretch is over, so that nothing says the drive got there; or, under a speed law
    that commands a sense, the rotor turned against it in a held command after it had turned
    its way.
``ok``
    None of the above. With injected faults the reason says the drive rode through them.

A sense is judged over the second half of each held command (of a throttle: each level above
0): the rotor's mean speed there turns the commanded way, or the wrong way, when it exceeds
:data:`SENSE_SHARE` of the rated speed.

Held stretches are the intervals in which neither the speed reference nor the load changes
(ramps and sloped table segments are changes, not stretches). A stretch with a zero reference is
not judged: a sensorless drive cannot hold zero speed and coasts there. The settling allowance of
a stretch, unless ``verdict.settling_time`` gives it, is measured from its start, or from the
last hand-over to the observer inside it:

    allowance = J·|Δω|/T_max + t_law + SETTLE_MARGIN_S

with ``Δω`` the speed change the stretch asks for (from the reference before it, or from the
real speed at the hand-over), ``J`` the plant's, ``T_max`` the controller's torque limit, and
``t_law`` the time in which the speed law's closed loop (the PI's gains on the plant's J and B)
or reference model (MMRAS), a second-order system of natural frequency ω_n and damping ζ,
settles into the band: ``(ln(100/tol) + 2)/σ`` with ``σ`` its slowest pole's real part
(``ζ·ω_n`` for ζ ≤ 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from bldcsim import fault_kinds, loads
from bldcsim.analysis.reach import reachable_speed_rpm
from bldcsim.config import Settings
from bldcsim.control.loss_of_sync import SYNC_LOSS_NAMES, SYNC_LOSS_NONE
from bldcsim.control.parts import controller_parts, find, part_of
from bldcsim.control.protection import (
    PROTECTION_LOSS_OF_SYNC,
    PROTECTION_NAMES,
    PROTECTION_NONE,
    PROTECTION_STARTUP,
)
from bldcsim.control.supervisor import RUNNING
from bldcsim.params import ControllerParams
from bldcsim.profiles import sloped_segments
from bldcsim.signals import RPM_TO_RAD_S

SENSE_SHARE = 0.005
"""The share of the rated speed beyond which a rotor's mean speed turns it one way (below it:
at rest, for the judgement of a commanded sense)."""

BEFORE_CUT_S = 0.1
"""How long before a stuck-rotor cut-out the verdict's reason gives the rotor's mean speed, s."""

OK = "ok"
NOT_TRACKING = "not_tracking"
START_FAILED = "start_failed"
TRIPPED = "tripped"
DIVERGED = "diverged"
STATUSES = (OK, NOT_TRACKING, START_FAILED, TRIPPED, DIVERGED)

SETTLE_MARGIN_S = 0.02
"""Added to every derived settling allowance, s."""
START_SHARE = 0.5
"""A start succeeded once the real speed reached this share of the reference in its sense."""



@dataclass(frozen=True)
class Verdict:
    """``status`` (one of :data:`STATUSES`) and ``reason`` (empty when ok)."""

    status: str
    reason: str = ""


@dataclass(frozen=True)
class HeldStretch:
    """An interval ``[start_s, stop_s)`` with a constant reference and no load change.

    ``change_rpm`` is the reference step that begins it (0 after a load change).
    """

    start_s: float
    stop_s: float
    speed_rpm: float
    change_rpm: float


def law_settling_time(control: ControllerParams, settings: Settings) -> float | None:
    """The time in which the speed law's closed loop settles into the verdict's band on the
    plant's true inertia and damping, s (the law's own design rule), which the verdict allows
    after each change; None where ``verdict.settling_time`` gives the allowance instead. Taken
    once, from the parameters the run was built with."""
    if settings.verdict.settling_time is not None:
        return None
    return part_of(control.speed_law).settling_time(
        control.speed_law, settings.motor.inertia, settings.motor.damping,
        settings.verdict.speed_tolerance_pct)


def judge(frame: pd.DataFrame, settings: Settings, diverged: bool,
          settling_s: float | None) -> Verdict:
    """The verdict of one recorded run, and whether it rode through its injected faults.

    ``settling_s`` is the speed law's :func:`law_settling_time`. With faults, the reason names
    them: an ok run "rode through" them, any other verdict says which were injected.
    """
    verdict = _judge(frame, settings, diverged, settling_s)
    if not settings.faults:
        return verdict
    faults = "; ".join(_fault_text(fault) for fault in settings.faults)
    if verdict.status == OK:
        return Verdict(OK, f"rode through the injected faults: {faults}")
    return Verdict(verdict.status, f"{verdict.reason} (injected faults: {faults})")


def _fault_text(fault) -> str:
    """A fault entry as a person reads it."""
    details = ", ".join(f"{name} {getattr(fault, name)}"
                        for name in fault_kinds.find(fault.kind).fields)
    return f"{fault.kind} ({details}) at {fault.time:g} s"


def _judge(frame: pd.DataFrame, settings: Settings, diverged: bool,
           settling_s: float | None) -> Verdict:
    """The verdict of one recorded run (see the module documentation).

    Parameters
    ----------
    frame : pandas.DataFrame
        The record, with ``t``, ``speed_rpm``, ``speed_est_rpm``, ``mode`` and ``protection``.
    settings : Settings
        The settings of the run.
    diverged : bool
        Whether the simulation stopped early.
    settling_s : float or None
        The speed law's settling time (:func:`law_settling_time`).
    """
    t = frame["t"].to_numpy(dtype=float)
    if diverged:
        end = float(t[-1]) if t.size else 0.0
        return Verdict(DIVERGED, f"the simulation diverged at t = {end:.4g} s (a non-finite "
                                 "state or a runaway speed estimate); the record stops there")
    protection = frame["protection"].to_numpy()
    tripped = np.flatnonzero(protection != PROTECTION_NONE)
    if tripped.size:
        code = int(protection[tripped[0]])
        what = PROTECTION_NAMES.get(code, f"protection {code}")
        status = START_FAILED if code == PROTECTION_STARTUP else TRIPPED
        return Verdict(status, f"{what} at t = {t[tripped[0]]:.4g} s{_sync_cause(frame, code)}")
    speed = frame["speed_rpm"].to_numpy(dtype=float)
    cut_out = _cut_out(t, speed, frame)
    if cut_out is not None:
        return Verdict(TRIPPED, cut_out)
    end_s = settings.simulation.duration
    stretches = held_stretches(settings, end_s)
    failed_start = _start_failure(t, speed, frame["mode"].to_numpy(), stretches, settings)
    if failed_start:
        return Verdict(START_FAILED, failed_start)
    wrong_sense = _sense_failure(t, speed, settings)
    if wrong_sense is not None:
        return wrong_sense
    return _tracking(t, speed, frame, settings, stretches, settling_s)


def _sense_failure(t, speed, settings: Settings) -> Verdict | None:
    """For a speed law that commands a sense (module documentation): whether the rotor turned
    that way over the second half of each held command; None if it did, or the law commands
    a speed."""
    law = find("speed_law", controller_parts(settings)["speed_law"])
    if law.commanded_sense is None:
        return None
    threshold = SENSE_SHARE * settings.motor.rated_speed_rpm
    turned = False
    for start, stop, sense in law.commanded_sense(settings):
        window = (t >= 0.5 * (start + stop)) & (t < stop)
        if not np.any(window):
            continue
        mean = float(np.mean(sense * speed[window]))
        if mean < -threshold:
            way = "forward" if sense > 0.0 else "backward"
            what = (f"the rotor turned the wrong way: {sense * mean:+.1f} rpm on average from "
                    f"t = {0.5 * (start + stop):.4g} s to {stop:.4g} s, where the drive turns it "
                    f"{way} (from t = {start:.4g} s)")
            return Verdict(NOT_TRACKING if turned else START_FAILED, what)
        turned = turned or mean > threshold
    if turned:
        return None
    return Verdict(START_FAILED, "the rotor never turned the way the drive turns it: its mean "
                   "speed over the second half of each held command stayed within "
                   f"±{threshold:.3g} rpm")


def _cut_out(t, speed, frame: pd.DataFrame) -> str | None:
    """For a drive whose position source cut it (the ``cut_outs`` column), when it first did
    and how the rotor turned before; None if it never did."""
    if "cut_outs" not in frame:
        return None
    cuts = np.flatnonzero(frame["cut_outs"].to_numpy(dtype=float) > 0.0)
    if not cuts.size:
        return None
    at = float(t[cuts[0]])
    before = (t >= at - BEFORE_CUT_S) & (t < at)
    turning = (f"; the rotor turned at {float(np.mean(speed[before])):+.1f} rpm on average "
               f"over the {BEFORE_CUT_S:g} s before" if np.any(before) else "")
    return (f"the stuck-rotor cut-out (control.comparator.stuck_timeouts: too many forced "
            f"commutations without a crossing) cut the drive at t = {at:.4g} s{turning}")


def _sync_cause(frame: pd.DataFrame, code: int) -> str:
    """For a trip on the loss of synchronism, what saw the last loss (the ``sync_loss``
    column), else nothing."""
    if code != PROTECTION_LOSS_OF_SYNC or "sync_loss" not in frame:
        return ""
    causes = frame["sync_loss"].to_numpy(dtype=float)
    causes = causes[np.isfinite(causes) & (causes != SYNC_LOSS_NONE)]
    if not causes.size:
        return ""
    cause = int(causes[-1])
    return f"; the last loss: {SYNC_LOSS_NAMES.get(cause, f'cause {cause}')}"


def held_stretches(settings: Settings, end_s: float) -> list[HeldStretch]:
    """The held stretches of the speed reference and the load within ``[0, end_s)``."""
    changes = _reference_changes(settings) + _load_changes(settings)
    changes = sorted((a, b) for a, b in changes if a < end_s)
    stretches = []
    start, before = 0.0, settings.simulation.initial_speed_rpm
    for a, b in [*changes, (end_s, end_s)]:
        if a > start:
            value = reference_rpm(settings, start)
            stretches.append(HeldStretch(start, a, value, value - before))
        if b > start:  # the reference before this change, for the stretch after it
            before = reference_rpm(settings, a - 1e-9) if a > 0.0 else before
        start = max(start, b)
    return stretches


def reference_rpm(settings: Settings, t: float) -> float:
    """The speed reference at ``t``, rpm (the profile of :mod:`bldcsim.profiles`)."""
    ref = settings.reference
    if ref.kind == "table":
        return float(np.interp(t, ref.table_time, ref.table_speed_rpm))
    if t < ref.time:
        return ref.initial_speed_rpm
    if ref.kind == "ramp" and t < ref.time + ref.ramp_duration:
        share = (t - ref.time) / ref.ramp_duration
        return ref.initial_speed_rpm + share * (ref.speed_rpm - ref.initial_speed_rpm)
    return ref.speed_rpm


def _reference_changes(settings: Settings) -> list[tuple[float, float]]:
    """Intervals ``(a, b)`` in which the reference changes (``a == b`` for a step)."""
    ref = settings.reference
    if ref.kind == "table":
        return sloped_segments(ref.table_time, ref.table_speed_rpm)
    if ref.speed_rpm == ref.initial_speed_rpm or ref.time <= 0.0 and ref.kind == "step":
        return []
    return [(ref.time, ref.time + (ref.ramp_duration if ref.kind == "ramp" else 0.0))]


def _load_changes(settings: Settings) -> list[tuple[float, float]]:
    """Intervals in which the load torque changes (speed-dependent loads do not count)."""
    return loads.find(settings.load.kind).changes(settings.load)


def _start_failure(t, speed, mode, stretches: list[HeldStretch], settings: Settings) -> str:
    """Why the drive failed to start, or an empty string."""
    first = next((s for s in stretches if s.speed_rpm != 0.0), None)
    if first is None:
        return ""
    after = t >= first.start_s
    sense = math.copysign(1.0, first.speed_rpm)
    if not np.any(mode[after] == RUNNING):
        return (f"the start-up had not handed over to the observer by the end of the run at "
                f"{t[-1]:.4g} s (reference {first.speed_rpm:+.0f} rpm from "
                f"t = {first.start_s:.4g} s)")
    peak = float(np.max(sense * speed[after])) if np.any(after) else 0.0
    reach = _reach(settings, first)
    if peak < START_SHARE * min(abs(first.speed_rpm), reach):
        beyond = (f"; the motor can reach about {sense * reach:+.0f} rpm there"
                  if reach < abs(first.speed_rpm) else "")
        return (f"the rotor never started: it reached {sense * peak:+.1f} rpm at most against "
                f"the reference {first.speed_rpm:+.0f} rpm from t = {first.start_s:.4g} s"
                f"{beyond}")
    return ""


def _reach(settings: Settings, stretch: HeldStretch) -> float:
    """The speed the motor can reach in the stretch's sense under its load, rpm."""
    return reachable_speed_rpm(settings, math.copysign(1.0, stretch.speed_rpm),
                               0.5 * (stretch.start_s + stretch.stop_s))


def _tracking(t, speed, frame, settings: Settings, stretches: list[HeldStretch],
              settling_s: float | None) -> Verdict:
    """Whether the real speed stays in the band over every judged stretch."""
    tolerance = settings.verdict.speed_tolerance_pct
    mode = frame["mode"].to_numpy()
    estimate = frame["speed_est_rpm"].to_numpy(dtype=float)
    inertia = settings.motor.inertia
    judged = [s for s in stretches if s.speed_rpm != 0.0]
    for stretch in judged:
        inside = (t >= stretch.start_s) & (t < stretch.stop_s)
        start, change = _settle_from(t, speed, mode, inside, stretch)
        allowance = settings.verdict.settling_time
        if allowance is None:
            allowance = (inertia * abs(change) * RPM_TO_RAD_S / settings.control.torque_limit
                         + settling_s + SETTLE_MARGIN_S)
        window = inside & (t >= start + allowance)
        if not np.any(window):
            if stretch is judged[-1] and stretch.stop_s >= settings.simulation.duration:
                return Verdict(NOT_TRACKING, (
                    f"the run ends at {stretch.stop_s:.4g} s, before the settling allowance of "
                    f"{allowance:.3g} s from t = {start:.4g} s is over: nothing shows the drive "
                    "reached its reference (lengthen simulation.duration or set "
                    "verdict.settling_time)"))
            continue
        band = tolerance / 100.0 * abs(stretch.speed_rpm)
        error = speed[window] - stretch.speed_rpm
        worst = int(np.argmax(np.abs(error)))
        if abs(error[worst]) > band:
            at = t[window][worst]
            reach = _reach(settings, stretch)
            if reach < abs(stretch.speed_rpm) - band:
                sense = math.copysign(1.0, stretch.speed_rpm)
                return Verdict(NOT_TRACKING, (
                    f"the reference {stretch.speed_rpm:+.0f} rpm from t = "
                    f"{stretch.start_s:.4g} s is beyond the motor's reach: about "
                    f"{sense * reach:+.0f} rpm at {settings.inverter.dc_voltage:g} V under this "
                    f"load (the voltage limit); the rotor turned at {speed[window][-1]:.1f} rpm "
                    f"at the end of the stretch"))
            return Verdict(NOT_TRACKING, (
                f"at t = {at:.4g} s the rotor turned at {speed[window][worst]:.1f} rpm against "
                f"the reference {stretch.speed_rpm:.0f} rpm ± {tolerance:g} % (judged from "
                f"{start + allowance:.4g} s to {stretch.stop_s:.4g} s); the controller's "
                f"estimate was {estimate[window][worst]:.1f} rpm; at the end of the stretch "
                f"the rotor turned at {speed[window][-1]:.1f} rpm"))
    return Verdict(OK)


def _settle_from(t, speed, mode, inside, stretch: HeldStretch) -> tuple[float, float]:
    """Where the allowance of a stretch starts and the speed change it covers, rpm.

    From the last hand-over to the observer inside the stretch, if there is one, with the
    change from the real speed there; else from the stretch's start and its reference step.
    """
    index = np.flatnonzero(inside)
    running = mode[index] == RUNNING
    entries = index[1:][running[1:] & ~running[:-1]] if index.size > 1 else index[:0]
    if entries.size:
        last = int(entries[-1])
        return float(t[last]), stretch.speed_rpm - float(speed[last])
    return stretch.start_s, stretch.change_rpm
