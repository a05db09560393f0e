"""Position source ``"zero_crossing"``: back-EMF zero-crossing detection (Theory, "Zero-crossing
detection").

The industry's sensorless method for six-step drives. In each sector one phase floats; its
back-EMF crosses zero at the sector's middle, 30° electrical before the next commutation. The
source reads the floating terminal against the virtual neutral, the mean of the three terminal
voltages (:mod:`bldcsim.control.floating_phase`), each averaged over the last control period as
the measurements are (a sample stands for the middle of its period), or, with
``observer.zero_crossing.reference = "half_dc"``, the floating terminal sampled at the control
instant, the middle of the centre-aligned PWM's on-time, against half the DC link (where the
neutral sits while the pair conducts; a period without on-time gives no sample):

- an optional RC low-pass on each terminal (``observer.zero_crossing.filter_time_constant``),
  whose lag behind a ramp, ``Tc/(e^{Tc/τ} − 1)``, is taken off the crossing's time;
- **blanking**: for ``blanking_deg`` after each commutation the comparator is not read, and
  after that until the floating terminal has left the rails: the outgoing phase's current
  still flows through a freewheeling diode and clamps its terminal to a rail
  (demagnetisation) until it has died out;
- then the crossing is looked for in the expected direction only, ``confirm_samples``
  consecutive samples past zero confirming it (a digital filter). Its time is interpolated
  between the last sample before zero and the first one past it. A sector whose first sample
  after the blanking is already past zero shows no crossing, only a clamp or a rotor ahead of
  the drive: the crossing is taken at that sample and counted as *unconfirmed*; one that has
  not come two 60° intervals after the previous crossing (at the speed then, or half the
  hand-over speed if slower) is *missed* and taken at once;
- the angle runs on from the crossing (the sector's middle) at the speed and acceleration of
  the last two crossing intervals whose ends were both confirmed (an interval with an
  unconfirmed or missed end only bounds the speed), so that the drive commutates 30° after it
  also while the rotor accelerates: the six-step stage predicts that instant from the angle and
  speed and commutates there within the period, as a commutation timer does (the source's
  ``timed_commutation``); before the crossing the angle runs on from the commutation (its time
  within the period from the timer's ``COMMUTED_SHARE``) but waits just short of the middle.
  The sector is the one whose pair the commutation stage drives (read from the commanded legs,
  so a timing advance of the stage shifts the floating phase with it). The speed the drive
  reads is the last interval's mean, not run on with that acceleration: the difference of two
  interval speeds is noisy, and fed to the speed loop it made the loop limit-cycle with a rotor
  lighter than the nominal one or with voltage noise.

The detector sees the synchronism lost itself (``lost``, with the reason's code of
:mod:`bldcsim.control.loss_of_sync`) on ``desync_crossings`` unconfirmed or missed crossings in
a row, or, while the drive runs, when no crossing has come *in pattern* for the 60° interval of
a rotor at half the hand-over speed, the slowest the detector follows: a confirmed crossing
is in pattern if its interval lies within :data:`PATTERN_RATIO` of the last clean one (or
follows an end that was not seen). A rotor that stalls under load and turns back never crosses
in pattern again: at zero duty its floating terminal sits at a rail, where no crossing is read
at all, and the crossings of a rotor swinging to and fro come out of pattern. So the drive
sees the loss within that interval of the last good crossing (0.13 s on the paper motor),
not after ``desync_crossings`` timeouts at the slowest speed (1.6 s there).
``handover_crossings`` (``[startup]``) confirmed ones in a row in the commanded sense
are the lock the start-up hands over on. The speed from the EMF (for the loss-of-sync
detection's mismatch test) is the floating phase's apparent EMF over the shape the angle
estimate expects there. With every leg off (coasting) the three terminals show the EMF vector,
from which :func:`catch` takes the angle.

Position source ``"integration"`` (Theory, "Back-EMF integration") is this detector with another
commutation:
from the crossing on it integrates the floating phase's apparent EMF and commutates when the
integral reaches the flux that the motor's EMF shape gathers over 30°, ``(Ke/p)·∫ f_app dθ_e``
(:func:`build_integration`), which does not depend on the speed: a rotor that speeds up or
slows down within the sector is commutated where it is, not where the last intervals predicted.
The integral starts at the crossing, after the blanking and the diode clamp, so the
demagnetisation spike is not in it. Its angle between crossing and commutation runs on timed,
waiting short of the commutation for the flux; twice the expected time without it is a bad
crossing (towards ``lost``).

The start-up parks the rotor and starts this source on it at rest (``Part.startup =
"from_rest"``, :mod:`bldcsim.control.startup`): the first crossing, 30° from the parked angle,
gives the uniform acceleration from rest, and the source commutates from then on. It needs the
six-step stage, whose floating phase it reads.
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import ConfigError, MotorSettings, Settings
from bldcsim.control import emf_position as ep
from bldcsim.control import floating_phase as fp
from bldcsim.control.dtc import sector_from_angle
from bldcsim.control.loss_of_sync import SYNC_LOSS_CROSSINGS, SYNC_LOSS_NONE, SYNC_LOSS_OVERDUE
from bldcsim.control.motor_model import shape_kind, unit_emf_peak
from bldcsim.control.parts import Part, PositionEstimate, register
from bldcsim.control.supervisor import RUNNING
from bldcsim.control.timer import COMMUTED_SHARE
from bldcsim.emf_shapes import half_ramp_rad
from bldcsim.inlining import INLINE
from bldcsim.signals import Signal, clarke
from bldcsim.state_layout import slots

WAIT_MARGIN = 1e-6  # rad: how far short of the middle the angle waits for the crossing
PARKED_SHAPE = 2.0  # |f_x − (f_y + f_z)/2| of the floating phase at a parking angle
CLAMP_SHARE = 0.02  # a floating terminal within this share of Vdc of a rail is clamped
TIMEOUT_INTERVALS = 2.0  # a crossing later than this many 60° intervals is missed
EMF_SHAPE_FLOOR = 0.5  # the EMF speed is read where the expected shape is at least this
ACCELERATION_LIMIT = 0.5  # |α|·interval at most this share of the interval's speed
SLOWEST_HANDOVER_SHARE = 0.5  # the timeout's slowest speed, share of the hand-over speed
PATTERN_RATIO = 2.0  # a clean interval within this factor of the last one is in pattern

# The detector's state: its real numbers, and its modes, counts and flags (int64).
Floats, FLOAT_SLOTS = slots("Floats", __name__, """
OFFSET COMMUTATION_TIME CROSSING_TIME INTERVAL INTERVAL_SPEED SPEED_AT_CROSSING
ACCELERATION BEFORE_TIME BEFORE_VALUE AFTER_TIME AFTER_VALUE SPEED_EMF
LAST_TIME FILTER_A FILTER_B FILTER_C COAST_ALPHA COAST_BETA REST_DISTANCE
START_TIME ALIGN_EMF FLUX GOOD_TIME
""")
Ints, INT_SLOTS = slots("Ints", __name__, """
TRACKING SENSE SECTOR CROSSED GENUINE SEEN_BEFORE AFTER_COUNT GOOD_STREAK
BAD_STREAK FILTER_STARTED DIRECTION CLAMP_OVER ONE_LEG_OFF INTERVAL_CLEAN
OVERDUE
""")


class ZeroCrossingParams(NamedTuple):
    """The comparator, its filters, and the motor model of the EMF speed."""

    filter_weight: float  # 1 − e^{−Tc/τ} of the RC low-pass (1: none)
    filter_lag: float  # s, its lag behind a ramp
    blanking_rad: float  # electrical rad after each commutation
    confirm_samples: int
    desync_crossings: int
    lock_crossings: int  # confirmed crossings in a row the start-up hands over on
    slowest_speed_e: float  # electrical rad/s below which a crossing is missed at once
    pole_pairs: float
    ke: float  # nominal V·s/rad
    shape_kind: int
    half_ramp_rad: float
    unit_emf_peak: float  # max |f_αβ|: the scale of the reported |ê|
    control_period: float  # s, Tc
    flux_threshold: float  # V·s of the floating phase's EMF from the crossing to the
    # commutation (the integration source's); 0: the commutation is timed
    half_dc: bool  # compare the on-time sample with Vdc/2 (else the period means' neutral)


IntegrationParams = NamedTuple("IntegrationParams", list(ZeroCrossingParams.__annotations__
                                                          .items()))
IntegrationParams.__doc__ = """The integration source's: the zero-crossing source's, with its
flux threshold set (a record of its own, so that the source is a part of its own)."""


class ZeroCrossingState(NamedTuple):
    """The detector's state and, for the coasting rotor, the EMF vector's turning sense."""

    floats: np.ndarray  # Floats
    ints: np.ndarray  # Ints, int64
    emf_position: ep.EmfPositionState


def build_zero_crossing(settings: Settings, nominal: MotorSettings) -> ZeroCrossingParams:
    """The comparator's settings, checked against the commutation stage.

    Raises
    ------
    ConfigError
        If the commutation stage is not ``six_step`` (only it leaves a phase floating for a
        whole sector), or its timing advance would move the crossing out of the sector's
        floating time after the blanking.
    """
    c, zc = settings.control, settings.observer.zero_crossing
    if c.commutation != "six_step":
        raise ConfigError(
            f"control.commutation: the zero_crossing source reads the phase that six-step "
            f"commutation leaves floating; set it to 'six_step' (got {c.commutation!r})")
    if not zc.blanking_deg - 30.0 < c.pwm.advance_deg < 30.0:
        raise ConfigError(
            f"control.pwm.advance_deg: with zero-crossing detection it must lie within "
            f"({zc.blanking_deg - 30.0:g}, 30) degrees, so that each crossing falls after the "
            f"blanking and before the commutation (got {c.pwm.advance_deg:g})")
    tc = c.control_period
    tau = zc.filter_time_constant
    weight = 1.0 if tau == 0.0 else -math.expm1(-tc / tau)
    return ZeroCrossingParams(
        filter_weight=weight,
        filter_lag=0.0 if tau == 0.0 else tc / math.expm1(tc / tau),
        blanking_rad=math.radians(zc.blanking_deg),
        confirm_samples=zc.confirm_samples,
        desync_crossings=zc.desync_crossings,
        lock_crossings=settings.startup.handover_crossings,
        slowest_speed_e=(SLOWEST_HANDOVER_SHARE * settings.startup.handover_emf_fraction
                         * nominal.rated_speed_rpm * math.pi / 30.0 * nominal.poles / 2.0),
        pole_pairs=nominal.poles / 2.0,
        ke=nominal.ke,
        shape_kind=shape_kind(nominal),
        half_ramp_rad=half_ramp_rad(nominal.flat_top_deg),
        unit_emf_peak=unit_emf_peak(nominal),
        control_period=tc,
        flux_threshold=0.0,
        half_dc=zc.reference == "half_dc",
    )


def build_integration(settings: Settings, nominal: MotorSettings) -> IntegrationParams:
    """The zero-crossing source's detector (:func:`build_zero_crossing`), and the flux its
    floating phase's EMF gathers from the crossing to the commutation 30° later:
    ``Φ = (Ke/p)·∫ f_app dθ_e`` over those 30° (``f_app`` the virtual-neutral comparator's
    apparent EMF shape), the same at every speed.

    Raises
    ------
    ConfigError
        As :func:`build_zero_crossing`; for an RC filter (its lag would delay the integral by
        as much at every speed, an angle that grows with the speed); and for the ``half_dc``
        reference (its on-time samples read a rail where the floating phase's diode conducts
        in the off-time).
    """
    if settings.observer.zero_crossing.filter_time_constant > 0.0:
        raise ConfigError(
            "observer.zero_crossing.filter_time_constant: the integration source integrates "
            "the terminal voltages as measured (an RC filter's lag would delay each "
            "commutation by a fixed time); set it to 0")
    if settings.observer.zero_crossing.reference == "half_dc":
        raise ConfigError(
            "observer.zero_crossing.reference: the integration source integrates the period "
            "means against the virtual neutral; an on-time sample against half the link reads "
            "a rail late in a sector, where the floating phase's diode conducts in the PWM's "
            "off-time (the integral would reach its threshold 3-7 degrees early); use "
            "'virtual_neutral'")
    params = build_zero_crossing(settings, nominal)
    return IntegrationParams(*params._replace(
        flux_threshold=nominal.ke / params.pole_pairs * _unit_flux(params)))


def _unit_flux(params: ZeroCrossingParams) -> float:
    """``∫ f_app dθ_e`` over the 30° after a crossing (sector 1's, forward), electrical rad."""
    from scipy.integrate import quad  # here: scipy.integrate costs every process 40 MB

    middle = fp.sector_middle(1)
    floating = fp.FLOATING_PHASE[1]

    def shape(theta: float) -> float:
        return fp.CROSSING_SLOPE[1] * fp.apparent_emf_shape(theta, floating, params.shape_kind,
                                                            params.half_ramp_rad)
    return quad(shape, middle, middle + 0.5 * fp.SECTOR_WIDTH, limit=200)[0]


def new_zero_crossing_state(params: ZeroCrossingParams, signals: np.ndarray
                            ) -> ZeroCrossingState:
    """Not tracking: the start-up drives the motor until :func:`start`."""
    ints = np.zeros(INT_SLOTS, dtype=np.int64)
    ints[Ints.SENSE] = 1
    ints[Ints.SECTOR] = 1
    return ZeroCrossingState(np.zeros(FLOAT_SLOTS), ints, ep.new_emf_position_state())


@njit(cache=True, inline=INLINE)
def estimate(params, tables, state, k, meas, last_legs, aligning, mode, direction, signals,
             timer):
    """The crossing detector over the last period, then the angle and speed (module
    docstring)."""
    f, n = state.floats, state.ints
    tc = params.control_period
    t = k * tc
    f[Floats.LAST_TIME] = t
    n[Ints.DIRECTION] = direction
    v_a, v_b, v_c = _filtered(f, n, meas.terminal_voltages, params.filter_weight)
    all_off = last_legs[0] == 0 and last_legs[1] == 0 and last_legs[2] == 0
    if all_off:
        raw_a, raw_b, raw_c = meas.terminal_voltages
        f[Floats.COAST_ALPHA], f[Floats.COAST_BETA] = clarke(raw_a, raw_b, raw_c)
    else:
        f[Floats.COAST_ALPHA], f[Floats.COAST_BETA] = 0.0, 0.0
    turn = ep.turn_sense(state.emf_position, f[Floats.COAST_ALPHA], f[Floats.COAST_BETA], tc)
    n[Ints.ONE_LEG_OFF] = _only_leg_off(last_legs)
    if n[Ints.ONE_LEG_OFF] >= 0:
        x = n[Ints.ONE_LEG_OFF]
        f[Floats.ALIGN_EMF] = 1.5 * ((v_a, v_b, v_c)[x] - (v_a + v_b + v_c) / 3.0)
    if n[Ints.TRACKING] == 0:
        return _idle_estimate(params, tables, f, n, turn, direction, signals)
    sense = n[Ints.SENSE]
    _follow_commanded_sector(f, n, last_legs, sense, t - tc + timer[COMMUTED_SHARE] * tc)
    sector = n[Ints.SECTOR]
    floating = fp.FLOATING_PHASE[sector]
    if params.half_dc:
        # The floating terminal at the on-time's middle against half the link: its EMF, less
        # half the conducting pair's (zero on their flat tops), as the neutral's below.
        v_floating = meas.terminal_samples[floating]
        seen = v_floating - 0.5 * meas.dc_voltage
        sample_time = t - params.filter_lag
        readable = fp.commanded_sector(last_legs, sense) != 0  # (no on-time: no sample)
    else:
        v_floating = (v_a, v_b, v_c)[floating]
        seen = 1.5 * (v_floating - (v_a + v_b + v_c) / 3.0)
        sample_time = t - 0.5 * tc - params.filter_lag
        readable = True
    oriented = seen * fp.CROSSING_SLOPE[sector]  # past zero: > 0, in either sense
    speed_e = _speed_now(f, t)
    if n[Ints.CROSSED] > 0:
        f[Floats.FLUX] += oriented * tc
    else:
        blanking = params.blanking_rad / speed_e if speed_e > 0.0 else 0.0
        if readable and t - tc >= f[Floats.COMMUTATION_TIME] + blanking and _clamp_over(
                f, n, v_floating, meas.dc_voltage):
            # The EMF gathered since the last sample short of zero (the integral's start).
            f[Floats.FLUX] = 0.0 if oriented < 0.0 else f[Floats.FLUX] + oriented * tc
            _compare(params, f, n, oriented, sample_time)
        timeout = TIMEOUT_INTERVALS * fp.SECTOR_WIDTH / max(speed_e, params.slowest_speed_e)
        if n[Ints.CROSSED] == 0 and t - f[Floats.CROSSING_TIME] > timeout:
            _record_crossing(params, f, n, t, False, True)
        speed_e = _speed_now(f, t)
    if mode == RUNNING and (t - f[Floats.GOOD_TIME] - confirmation_delay(params)
                            > fp.SECTOR_WIDTH / params.slowest_speed_e):
        n[Ints.OVERDUE] = 1
    if n[Ints.CROSSED] == 0:
        f[Floats.OFFSET] = min(f[Floats.OFFSET] + speed_e * tc, -WAIT_MARGIN)
    elif f[Floats.REST_DISTANCE] == 0.0:
        tau = t - f[Floats.CROSSING_TIME]
        f[Floats.OFFSET] = (f[Floats.SPEED_AT_CROSSING] * tau
                            + 0.5 * f[Floats.ACCELERATION] * tau * tau)
        if params.flux_threshold > 0.0:
            _integrated_offset(params, f, n)
    # (else a start from rest whose rotor was already past zero: the offset is at the sector's
    # end, and the drive commutates now)
    if _off_the_rails(v_floating, meas.dc_voltage):
        # (A floating terminal at a rail carries a diode's current: its EMF is not seen. High-
        # side PWM forward-biases the lower diode in the off-time late in a sector.)
        _read_emf_speed(params, f, n, seen, floating, speed_e, t - sample_time)
    if f[Floats.OFFSET] >= 0.5 * fp.SECTOR_WIDTH:  # 30° after the crossing: the next sector
        _enter_sector(f, n, fp.next_sector(sector, sense), f[Floats.OFFSET] - fp.SECTOR_WIDTH, t)
    theta_e = (fp.SECTOR1_MIDDLE + (n[Ints.SECTOR] - 1.0) * fp.SECTOR_WIDTH
               + sense * f[Floats.OFFSET])
    speed = sense * _measured_speed(f) / params.pole_pairs
    speed_emf = sense * f[Floats.SPEED_EMF]
    signals[Signal.SPEED_EMF_RPM] = speed_emf
    return PositionEstimate(theta_e, speed, float(sense), True,
                            params.ke * f[Floats.SPEED_EMF] * params.unit_emf_peak, speed_emf,
                            f[Floats.SPEED_EMF], math.nan)


@njit(cache=True, inline=INLINE)
def _integrated_offset(params, f, n) -> None:
    """The integration source's commutation: at the flux threshold, whatever the timed angle
    says; short of it the angle runs on timed but waits before the commutation, up to a
    sector's width (twice the expected time: the rotor has slowed or stopped, a bad crossing
    then)."""
    if f[Floats.FLUX] >= params.flux_threshold:
        f[Floats.OFFSET] = 0.5 * fp.SECTOR_WIDTH
    elif f[Floats.OFFSET] >= fp.SECTOR_WIDTH:
        n[Ints.GOOD_STREAK] = 0
        n[Ints.BAD_STREAK] += 1
        f[Floats.OFFSET] = 0.5 * fp.SECTOR_WIDTH
    elif f[Floats.OFFSET] >= 0.5 * fp.SECTOR_WIDTH:
        f[Floats.OFFSET] = 0.5 * fp.SECTOR_WIDTH - WAIT_MARGIN


@njit(cache=True, inline=INLINE)
def _idle_estimate(params, tables, f, n, turn, direction, signals) -> PositionEstimate:
    """Not tracking: the EMF vector of the terminals, where every leg is off (coasting); where
    one leg is off (the alignment), the speed magnitude from that phase's apparent EMF, whose
    shape is ±2 at the parking angles of the 120° trapezoid (:data:`PARKED_SHAPE`), to tell a
    still rotor."""
    e_alpha, e_beta = f[Floats.COAST_ALPHA], f[Floats.COAST_BETA]
    emf = math.sqrt(e_alpha * e_alpha + e_beta * e_beta)  # (faster than hypot)
    sense = turn if turn != 0.0 else float(direction)
    theta_e = ep.emf_angle(sense * e_alpha, sense * e_beta, tables.psi_start,
                           tables.theta_of_psi)
    unit = ep.unit_emf_magnitude(theta_e, params.shape_kind, params.half_ramp_rad)
    magnitude = emf / (params.ke * unit)
    if n[Ints.ONE_LEG_OFF] >= 0:
        magnitude = abs(f[Floats.ALIGN_EMF]) / (PARKED_SHAPE * params.ke)
    signals[Signal.SPEED_EMF_RPM] = turn * magnitude
    return PositionEstimate(theta_e, 0.0, turn, False, emf, turn * magnitude, magnitude,
                            math.nan)


@njit(cache=True, inline=INLINE)
def _only_leg_off(legs) -> int:
    """The index of the one leg that is off, or −1 (none, or more than one)."""
    off = -1
    for x in range(3):
        if legs[x] == 0:
            if off >= 0:
                return -1
            off = x
    return off


@njit(cache=True, inline=INLINE)
def _filtered(f, n, voltages, weight: float) -> tuple[float, float, float]:
    """The terminal voltages through the RC low-pass (started at the first sample)."""
    v_a, v_b, v_c = voltages
    if n[Ints.FILTER_STARTED] == 0:
        n[Ints.FILTER_STARTED] = 1
        f[Floats.FILTER_A], f[Floats.FILTER_B], f[Floats.FILTER_C] = v_a, v_b, v_c
    else:
        f[Floats.FILTER_A] += weight * (v_a - f[Floats.FILTER_A])
        f[Floats.FILTER_B] += weight * (v_b - f[Floats.FILTER_B])
        f[Floats.FILTER_C] += weight * (v_c - f[Floats.FILTER_C])
    return f[Floats.FILTER_A], f[Floats.FILTER_B], f[Floats.FILTER_C]


@njit(cache=True, inline=INLINE)
def _follow_commanded_sector(f, n, last_legs, sense: float, applied_at: float) -> None:
    """Take the sector of the pair the stage drove at the end of the last period, where that
    differs from the source's own: the stage commutated ahead of it (at its predicted instant
    ``applied_at`` within the period, or at a timing advance), or it is the stage's first
    period on the source.

    Commutated on to the next sector, the angle of the last instant (which the period's run-on
    then brings to now) lies before the new sector by the advance and by the share of the
    period before the commutation: it is kept there, not moved to the sector's start."""
    commanded = fp.commanded_sector(last_legs, sense)
    if commanded == 0 or commanded == n[Ints.SECTOR]:
        return
    theta_e = (fp.SECTOR1_MIDDLE + (n[Ints.SECTOR] - 1.0) * fp.SECTOR_WIDTH
               + sense * f[Floats.OFFSET])
    offset = fp.offset_from_middle(theta_e, commanded, sense)
    commutated_on = commanded == fp.next_sector(n[Ints.SECTOR], sense)
    _enter_sector(f, n, commanded, offset, applied_at)
    if commutated_on:
        f[Floats.OFFSET] = min(max(offset, -1.5 * fp.SECTOR_WIDTH), -WAIT_MARGIN)


@njit(cache=True, inline=INLINE)
def _enter_sector(f, n, sector: int, offset: float, t: float) -> None:
    """Commutated into ``sector`` at ``t``: blank, then look for its crossing afresh."""
    n[Ints.SECTOR] = sector
    f[Floats.OFFSET] = min(max(offset, WAIT_MARGIN - 0.5 * fp.SECTOR_WIDTH), -WAIT_MARGIN)
    f[Floats.COMMUTATION_TIME] = t
    n[Ints.CROSSED] = 0
    n[Ints.CLAMP_OVER] = 0
    n[Ints.SEEN_BEFORE] = 0
    n[Ints.AFTER_COUNT] = 0
    f[Floats.FLUX] = 0.0


@njit(cache=True, inline=INLINE)
def _clamp_over(f, n, v_floating: float, v_dc: float) -> bool:
    """Whether the outgoing phase's diode no longer clamps the floating terminal to a rail:
    from the first sample after the commutation that lies off both rails."""
    if n[Ints.CLAMP_OVER] == 0 and _off_the_rails(v_floating, v_dc):
        n[Ints.CLAMP_OVER] = 1
    return n[Ints.CLAMP_OVER] > 0


@njit(cache=True, inline=INLINE)
def _off_the_rails(v_floating: float, v_dc: float) -> bool:
    """A floating terminal more than :data:`CLAMP_SHARE` of the link from either rail."""
    return CLAMP_SHARE * v_dc < v_floating < (1.0 - CLAMP_SHARE) * v_dc


@njit(cache=True, inline=INLINE)
def _compare(params, f, n, oriented: float, sample_time: float) -> None:
    """One comparator sample past the blanking: before zero, or one more past it."""
    if oriented < 0.0:
        n[Ints.SEEN_BEFORE] = 1
        f[Floats.BEFORE_TIME] = sample_time
        f[Floats.BEFORE_VALUE] = oriented
        n[Ints.AFTER_COUNT] = 0
        return
    if n[Ints.AFTER_COUNT] == 0:
        f[Floats.AFTER_TIME] = sample_time
        f[Floats.AFTER_VALUE] = oriented
    n[Ints.AFTER_COUNT] += 1
    if n[Ints.AFTER_COUNT] < params.confirm_samples:
        return
    if n[Ints.SEEN_BEFORE] > 0:
        share = -f[Floats.BEFORE_VALUE] / (f[Floats.AFTER_VALUE] - f[Floats.BEFORE_VALUE])
        crossing_time = f[Floats.BEFORE_TIME] + share * (f[Floats.AFTER_TIME]
                                                         - f[Floats.BEFORE_TIME])
        _record_crossing(params, f, n, crossing_time, True, False)
    else:
        _record_crossing(params, f, n, f[Floats.AFTER_TIME], False, False)  # past zero at once


@njit(cache=True, inline=INLINE)
def _record_crossing(params, f, n, t_crossing: float, genuine: bool, missed: bool) -> None:
    """A crossing at ``t_crossing``: the interval's speed, the acceleration of the last two
    confirmed intervals, the streaks."""
    if f[Floats.REST_DISTANCE] > 0.0 and not genuine:
        # Started at rest, but past zero at once: the rotor was not where it was parked (a
        # swing the alignment left). It is at least this far on: commutate now and take it at
        # rest at the next sector's start.
        _count_crossing(f, n, t_crossing, genuine)
        f[Floats.OFFSET] = 0.5 * fp.SECTOR_WIDTH
        f[Floats.REST_DISTANCE] = 0.5 * fp.SECTOR_WIDTH
        f[Floats.START_TIME] = t_crossing
        return
    if f[Floats.REST_DISTANCE] > 0.0:  # the first crossing of a rotor started at rest
        rise = max(t_crossing - f[Floats.START_TIME], 1e-9)
        acceleration = 2.0 * f[Floats.REST_DISTANCE] / (rise * rise)  # uniform, from rest
        f[Floats.REST_DISTANCE] = 0.0
        f[Floats.INTERVAL] = 0.0  # the next interval's mean speed is then compared with this speed
        f[Floats.INTERVAL_SPEED] = acceleration * rise
        n[Ints.INTERVAL_CLEAN] = 1
        f[Floats.ACCELERATION] = acceleration
        f[Floats.SPEED_AT_CROSSING] = acceleration * rise
        _count_crossing(f, n, t_crossing, genuine)
        return
    interval = t_crossing - f[Floats.CROSSING_TIME]
    clean = genuine and n[Ints.GENUINE] > 0  # both ends seen: the rotor's own 60°
    if genuine and (n[Ints.INTERVAL_CLEAN] == 0 or not clean or (
            f[Floats.INTERVAL] / PATTERN_RATIO <= interval <= PATTERN_RATIO * f[Floats.INTERVAL])):
        f[Floats.GOOD_TIME] = t_crossing
    if clean and interval > 0.0:
        speed = fp.SECTOR_WIDTH / interval  # the interval's mean: the speed at its middle
        acceleration = 0.0
        if n[Ints.INTERVAL_CLEAN] > 0:
            acceleration = ((speed - f[Floats.INTERVAL_SPEED])
                            / (0.5 * (interval + f[Floats.INTERVAL])))
            limit = ACCELERATION_LIMIT * speed / interval
            acceleration = min(max(acceleration, -limit), limit)
        f[Floats.INTERVAL] = interval
        f[Floats.INTERVAL_SPEED] = speed
        f[Floats.ACCELERATION] = acceleration
        f[Floats.SPEED_AT_CROSSING] = speed + 0.5 * acceleration * interval
    elif not clean:
        # An end taken where the rotor was not seen crossing. Past zero at once, it crossed
        # earlier (the speed is at least this interval's); missed, it crosses later (at most).
        speed = _speed_now(f, t_crossing)
        if interval > 0.0 and not genuine:
            bound = fp.SECTOR_WIDTH / interval
            speed = min(speed, bound) if missed else max(speed, bound)
        f[Floats.SPEED_AT_CROSSING] = speed
        f[Floats.ACCELERATION] = 0.0
    n[Ints.INTERVAL_CLEAN] = 1 if clean else 0
    _count_crossing(f, n, t_crossing, genuine)


@njit(cache=True, inline=INLINE)
def _count_crossing(f, n, t_crossing: float, genuine: bool) -> None:
    """The crossing's time and kind, and the streaks."""
    f[Floats.CROSSING_TIME] = t_crossing
    n[Ints.CROSSED] = 1
    n[Ints.GENUINE] = 1 if genuine else 0
    if genuine:
        n[Ints.GOOD_STREAK] += 1
        n[Ints.BAD_STREAK] = 0
    else:
        n[Ints.GOOD_STREAK] = 0
        n[Ints.BAD_STREAK] += 1


@njit(cache=True, inline=INLINE)
def _speed_now(f, t: float) -> float:
    """Electrical speed magnitude now, rad/s, from the last crossing on."""
    return max(f[Floats.SPEED_AT_CROSSING]
               + f[Floats.ACCELERATION] * (t - f[Floats.CROSSING_TIME]), 0.0)


@njit(cache=True, inline=INLINE)
def _measured_speed(f) -> float:
    """Electrical speed magnitude the drive reports, rad/s: the last interval's mean (or the
    bound an unclean one gives), not run on with the acceleration that times the commutation;
    after the first crossing of a start from rest, the speed at that crossing (twice the
    interval's mean at the uniform acceleration it measures).
    """
    return max(f[Floats.SPEED_AT_CROSSING] - 0.5 * f[Floats.ACCELERATION] * f[Floats.INTERVAL], 0.0)


@njit(cache=True, inline=INLINE)
def confirmation_delay(params) -> float:
    """The longest a crossing can precede its confirmation, s: half a period to the
    sample that stands for it, its confirming samples, and the filter's lag."""
    return (params.confirm_samples + 0.5) * params.control_period + params.filter_lag


@njit(cache=True, inline=INLINE)
def _read_emf_speed(params, f, n, seen: float, floating: int, speed_e: float, age: float
                    ) -> None:
    """The EMF speed from a sample past the blanking where the expected shape is large: the
    angle now (``OFFSET``, run on to this instant) less the ``age`` (s) of the sample."""
    if n[Ints.CROSSED] == 0 and n[Ints.SEEN_BEFORE] == 0:
        return  # blanked, or no sample since the commutation shows the EMF yet
    theta_sample = (fp.SECTOR1_MIDDLE + (n[Ints.SECTOR] - 1.0) * fp.SECTOR_WIDTH
                    + n[Ints.SENSE] * (f[Floats.OFFSET] - speed_e * age))
    unit = fp.apparent_emf_shape(theta_sample, floating, params.shape_kind,
                                 params.half_ramp_rad)
    if abs(unit) >= EMF_SHAPE_FLOOR:
        f[Floats.SPEED_EMF] = abs(seen) / (params.ke * abs(unit))


@njit(cache=True, inline=INLINE)
def correct(params, state, estimate, torque_est, inertia, damping, handover_speed):
    """Nothing to correct after the commutation: ``(speed, EMF speed)``."""
    return estimate.speed, estimate.speed_emf_magnitude


@njit(cache=True, inline=INLINE)
def start(params, state, theta_e, speed) -> None:
    """Take over at ``theta_e`` turning at ``speed`` (mechanical rad/s, signed; at rest, 0, in
    the commanded direction): wait for the present sector's crossing. A turning rotor's previous
    crossing is taken half an interval ago; a rotor at rest accelerates uniformly, which its
    first crossing measures."""
    f, n = state.floats, state.ints
    sense = n[Ints.DIRECTION] if speed == 0.0 else int(math.copysign(1.0, speed))
    speed_e = abs(speed) * params.pole_pairs
    n[Ints.TRACKING] = 1
    n[Ints.SENSE] = sense
    f[Floats.ACCELERATION] = 0.0
    n[Ints.GENUINE] = 0
    n[Ints.INTERVAL_CLEAN] = 0
    n[Ints.GOOD_STREAK] = 0
    n[Ints.BAD_STREAK] = 0
    n[Ints.OVERDUE] = 0
    f[Floats.GOOD_TIME] = f[Floats.LAST_TIME]
    f[Floats.SPEED_EMF] = abs(speed)
    f[Floats.SPEED_AT_CROSSING] = speed_e
    f[Floats.INTERVAL_SPEED] = speed_e
    if speed_e > 0.0:
        sector = sector_from_angle(theta_e + sense * WAIT_MARGIN)
    else:  # at rest: the sector whose crossing lies ahead, within 60°
        sector = sector_from_angle(theta_e + sense * 0.5 * fp.SECTOR_WIDTH)
    offset = fp.offset_from_middle(theta_e, sector, sense)
    if speed_e > 0.0:
        f[Floats.INTERVAL] = fp.SECTOR_WIDTH / speed_e
        f[Floats.CROSSING_TIME] = f[Floats.LAST_TIME] - 0.5 * f[Floats.INTERVAL]
        f[Floats.REST_DISTANCE] = 0.0
    else:
        f[Floats.INTERVAL] = 0.0
        f[Floats.CROSSING_TIME] = f[Floats.LAST_TIME]
        f[Floats.REST_DISTANCE] = max(-offset, WAIT_MARGIN)
        f[Floats.START_TIME] = f[Floats.LAST_TIME]
    _enter_sector(f, n, sector, offset, f[Floats.LAST_TIME])


@njit(cache=True, inline=INLINE)
def stop(params, state) -> None:
    """Stop tracking: the start-up drives the motor again."""
    state.ints[Ints.TRACKING] = 0
    ep.restart_rotation_sense(state.emf_position)


@njit(cache=True, inline=INLINE)
def catch(params, tables, state, sense, speed) -> float:
    """Catch a coasting rotor from the EMF vector of its floating terminals; the angle."""
    f = state.floats
    theta_e = ep.emf_angle(sense * f[Floats.COAST_ALPHA], sense * f[Floats.COAST_BETA],
                           tables.psi_start, tables.theta_of_psi)
    start(params, state, theta_e, speed)
    return theta_e


@njit(cache=True, inline=INLINE)
def locked(params, state, direction) -> bool:
    """``lock_crossings`` confirmed crossings in a row, turning in ``direction``."""
    n = state.ints
    return (n[Ints.TRACKING] > 0 and n[Ints.SENSE] == direction
            and n[Ints.GOOD_STREAK] >= params.lock_crossings)


@njit(cache=True, inline=INLINE)
def lost(params, state) -> int:
    """Why the detector no longer follows the rotor (a ``SYNC_LOSS_*`` code, 0 while it does):
    ``desync_crossings`` unconfirmed or missed crossings in a row, or, while the drive runs, no
    crossing in pattern for a rotor at the slowest speed's interval (module docstring)."""
    n = state.ints
    if n[Ints.TRACKING] == 0:
        return SYNC_LOSS_NONE
    if n[Ints.BAD_STREAK] >= params.desync_crossings:
        return SYNC_LOSS_CROSSINGS
    return SYNC_LOSS_OVERDUE if n[Ints.OVERDUE] > 0 else SYNC_LOSS_NONE


def samples_on_time(settings: Settings) -> bool:
    """The ``half_dc`` reference reads the floating terminal sampled at the control instant."""
    return settings.observer.zero_crossing.reference == "half_dc"


FUNCTIONS = {"estimate": estimate, "correct": correct, "start": start, "stop": stop,
             "catch": catch, "locked": locked, "lost": lost}

ZERO_CROSSING = register(Part(
    kind="position", name="zero_crossing", params_type=ZeroCrossingParams,
    build=build_zero_crossing, new_state=new_zero_crossing_state, sensorless=True,
    startup="from_rest", functions=FUNCTIONS, samples_terminals=samples_on_time,
    timed_commutation=True, compare_on=("six_step",),
))

INTEGRATION = register(Part(
    kind="position", name="integration", params_type=IntegrationParams,
    build=build_integration, new_state=new_zero_crossing_state, sensorless=True,
    startup="from_rest", functions=FUNCTIONS, samples_terminals=samples_on_time,
    compare_on=("six_step",),
))
