"""Shaft estimator ``"rls"``: recursive least squares of the shaft parameters (paper eqs. 22–25,
corrected; Theory, "Inertia and damping by RLS").

The shaft ``J·dω/dt = Te − T_L − B·ω`` is written, between two speed-loop periods, as
``y = φᵀ·θ`` with ``ω_k`` the mean EMF speed over period k, ``y = (ω_k − ω_{k−1})/Ts``,
``φ = [−(ω_k + ω_{k−1})/2, T̄e, −1, (T̄e_k − T̄e_{k−1})/Ts]`` and
``θ = [B/J, 1/J, T_L/J, κ]``, so ``Ĵ = 1/θ₂``, ``B̂ = θ₁/θ₂``, ``T̂_L = θ₃/θ₂``. The fourth
regressor is not in the paper: the EMF speed ``|ê|/Ke`` reads ``ω + κ·T̄e``, since the
observer's EMF takes up the resistance's error times the current (``κ ≈ ΔR/(2·Ke²)``), and
without it each change of the torque would look like an acceleration (on small motors, whose
EMF is small beside ``R·I``, Ĵ then followed the resistance's error). ``y`` and ``φ`` pass
through the same low-pass filter. The update is eq. (23)–(25) with a scalar output, so
``K = P·φ/(λ + φᵀ·P·φ)``.

Schedule: updates start once the EMF is large enough for a trustworthy speed and the speed
observer has stayed locked for a few ms (just after the hand-over, or while a start-up that went
backwards is turned round, the angle is off and T̂e is not the torque), after the filters
have seen a few time constants of data (STARTED counts the samples); once the speed has
settled on its reference (the speed observer's error, low-passed over half the settle time,
within the band for the settle time) J and B are frozen (at constant speed B/J and T_L/J are
collinear, so a later load step would be taken up by B and J) and only T_L/J is tracked, as a
random walk. After a hand-back to the start-up (:func:`rls_restart`) the estimates are kept
and the updates start again the same way: the last sample before the hand-back is a start-up
ago.

The EMF speed reads the speed times ``r = Ke/Ke_nominal`` and the torque estimate the torque
over it, so the fit finds ``J/r²`` and ``B/r²``. Once the speed has settled after the freeze,
the EMF speed against the estimated angle's progress gives ``r`` (:func:`emf_scale`): the
drive's own model, in which its torque estimate accelerates the shaft as the torque does the
rotor, takes ``J/r`` and ``B/r``, and the motor's own J and B are reported
(:func:`rls_part_estimates`).
"""

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bldcsim.config import MotorSettings, Settings
from bldcsim.control.motor_model import rated_emf
from bldcsim.control.parts import Part, register
from bldcsim.inlining import INLINE
from bldcsim.state_layout import slots

OUTPUT_NOISE_SHARE = 0.02  # default output noise, share of the largest acceleration
WARMUP_TIME_CONSTANTS = 1.0  # filter time constants of data before the first update
SETTLE_FILTER_SHARE = 0.5  # time constant of the settling test's filter / settle_time
LOCK_TIME_S = 5e-3  # the speed observer stays locked this long before the updates start
EMF_BIAS_PRIOR_SHARE = 0.25  # prior standard deviation of κ, share of R/Ke² (ΔR = ±50 %)


class RLSParams(NamedTuple):
    """Inertia / damping / load estimation schedule (Theory, "Inertia and damping by RLS")."""

    period: float  # s, the speed-loop period Ts
    forgetting: float
    filter_weight: float  # Ts/(τ + Ts) of the regressor low-pass
    warmup_steps: int  # speed periods of filtering before the first update
    start_emf: float  # V
    lock_steps: int  # speed periods the speed observer must stay locked before the start
    settle_band: float  # relative
    settle_steps: int  # speed periods
    settle_weight: float  # Ts/(τ + Ts) of the speed-error low-pass of the settling test
    load_random_walk: float  # (rad/s²)² per speed period
    output_noise: float  # rad/s², standard deviation of the RLS output y
    inertia: float  # kg·m², the controller's nominal J (the prior)
    damping: float  # N·m·s/rad, the nominal B
    torque_limit: float  # N·m, the prior's scale of T_L
    scale_steps: int  # settled speed periods the EMF scale is the mean of
    emf_bias: float  # rad/s per N·m, the prior's scale of κ: R/Ke² of the nominal motor


def build_rls(settings: Settings, nominal: MotorSettings) -> RLSParams:
    """Estimation schedule, thresholds scaled by the motor's rated EMF."""
    r, ts = settings.observer.rls, settings.control.speed_period
    return RLSParams(
        period=ts,
        forgetting=r.forgetting,
        filter_weight=ts / (r.filter_time_constant + ts),
        warmup_steps=int(math.ceil(WARMUP_TIME_CONSTANTS * r.filter_time_constant / ts)) + 1,
        start_emf=r.start_emf_fraction * rated_emf(nominal),
        lock_steps=max(1, int(math.ceil(LOCK_TIME_S / ts))),
        settle_band=r.settle_band,
        settle_steps=max(1, int(math.ceil(r.settle_time / ts))),
        settle_weight=ts / (SETTLE_FILTER_SHARE * r.settle_time + ts),
        load_random_walk=r.load_random_walk,
        output_noise=r.output_noise or OUTPUT_NOISE_SHARE * settings.control.torque_limit
        / nominal.inertia,
        inertia=nominal.inertia,
        damping=nominal.damping,
        torque_limit=settings.control.torque_limit,
        scale_steps=max(1, int(math.ceil(EMF_SCALE_WINDOW_S / ts))),
        emf_bias=EMF_BIAS_PRIOR_SHARE * nominal.resistance / nominal.ke**2,
    )

N = 4  # parameters: B/J, 1/J, T_L/J, κ
# The RLS state: θ, its covariance P (N×N, row-major), the filtered output and regressor, the
# last samples, the settling filter, the EMF scale's sums over the settled periods of its
# window and P·φ of the latest full update in floats (Rls); its counts of started, settled and
# locked periods and of the scale's samples, whether J and B are frozen and whether it restarts
# from a hand-back to the start-up (1 until the observer locks) in ints (RlsInts, int64).
Rls, RLS_FLOAT_SLOTS = slots(
    "Rls", __name__, "THETA COVARIANCE Y_FILTERED PHI_FILTERED SPEED_PREV TORQUE_PREV "
    "SPEED_ERROR_FILTERED EMF_SPEED_SUM ANGLE_SPEED_SUM P_PHI",
    {"THETA": N, "COVARIANCE": N * N, "PHI_FILTERED": N, "P_PHI": N})
RlsInts, RLS_INT_SLOTS = slots("RlsInts", __name__, "STARTED FROZEN SETTLED_STEPS LOCKED_STEPS "
                                                    "RESTARTING SCALE_SAMPLES")


class RlsState(NamedTuple):
    """The RLS state (:data:`Rls`, :data:`RlsInts`)."""

    floats: np.ndarray
    ints: np.ndarray


EMF_SCALE_RANGE = (0.5, 2.0)  # the EMF's scale against the nominal Ke is taken within this
EMF_SCALE_WINDOW_S = 0.09  # settled time after the freeze the scale is the mean over


def new_rls_state(inertia: float, damping: float, torque_limit: float,
                  output_noise: float, emf_bias: float) -> RlsState:
    """Start from the controller's nominal J and B, no load, no EMF bias.

    RLS with unit weights treats ``P`` as the parameter covariance in units of the output noise
    variance, so the prior covariance is divided by ``output_noise²`` (rad/s²)². The prior
    standard deviations are 100 % of the nominal B/J (at least 0.1 s⁻¹, so that a zero nominal B
    can still be learnt) and of 1/J, the torque limit's T/J for T_L/J, and ``emf_bias``
    (rad/s per N·m) for κ.
    """
    f = np.zeros(RLS_FLOAT_SLOTS)
    f[Rls.THETA:Rls.THETA + N] = (damping / inertia, 1.0 / inertia, 0.0, 0.0)
    scales = (max(damping / inertia, 0.1), 1.0 / inertia, torque_limit / inertia, emf_bias)
    for j in range(N):
        f[Rls.COVARIANCE + (N + 1) * j] = (scales[j] / output_noise) ** 2
    return RlsState(f, np.zeros(RLS_INT_SLOTS, dtype=np.int64))


@njit(cache=True)
def rls_estimates(state) -> tuple[float, float, float]:
    """``(Ĵ, B̂, T̂_L)`` from θ."""
    f = state.floats
    theta_2 = max(f[Rls.THETA + 1], 1e-12)
    return 1.0 / theta_2, f[Rls.THETA] / theta_2, f[Rls.THETA + 2] / theta_2


@njit(cache=True)
def rls_update(state, speed: float, speed_angle: float, torque_mean: float, speed_ref: float,
               speed_smooth: float, emf: float, locked: bool, rls: RLSParams) -> None:
    """One update at a speed-loop instant.

    Parameters
    ----------
    state : RlsState
        RLS state, updated in place.
    speed : float
        Mean EMF speed ``|ê|/(Ke_nominal·|f|)`` over the speed period that just ended, rad/s.
    speed_angle : float
        Mean speed over it from the estimated angle's progress, rad/s (for :func:`emf_scale`:
        exact on average, but too noisy period by period to be differentiated).
    torque_mean : float
        Mean estimated torque over that period, N·m.
    speed_ref : float
        Speed reference, rad/s (to detect the end of the commanded transient).
    speed_smooth : float
        The speed observer's estimate, rad/s: to decide that the speed has settled (the
        period's speed is too noisy for a 1 % band with noisy current sensors).
    emf : float
        Present ``|ê_αβ|``, V (to decide when to start).
    locked : bool
        Whether the speed observer is locked: it must have been for ``rls.lock_steps``
        periods to start.
    rls : RLSParams
    """
    f, c = state.floats, state.ints
    if c[RlsInts.STARTED] == 0 or c[RlsInts.RESTARTING] > 0:
        locking = emf > rls.start_emf and locked
        c[RlsInts.LOCKED_STEPS] = c[RlsInts.LOCKED_STEPS] + 1 if locking else 0
        if c[RlsInts.LOCKED_STEPS] >= rls.lock_steps:
            c[RlsInts.STARTED] = 1
            c[RlsInts.RESTARTING] = 0
            f[Rls.SPEED_PREV] = speed
            f[Rls.TORQUE_PREV] = torque_mean
        return
    a = rls.filter_weight
    if (c[RlsInts.FROZEN] > 0 and c[RlsInts.SETTLED_STEPS] >= rls.settle_steps
            and c[RlsInts.SCALE_SAMPLES] < rls.scale_steps):
        f[Rls.EMF_SPEED_SUM] += abs(speed)
        f[Rls.ANGLE_SPEED_SUM] += abs(speed_angle)
        c[RlsInts.SCALE_SAMPLES] += 1
    y = (speed - f[Rls.SPEED_PREV]) / rls.period
    phi = (-0.5 * (speed + f[Rls.SPEED_PREV]), 0.5 * (torque_mean + f[Rls.TORQUE_PREV]), -1.0,
           (torque_mean - f[Rls.TORQUE_PREV]) / rls.period)
    f[Rls.SPEED_PREV] = speed
    f[Rls.TORQUE_PREV] = torque_mean
    speed_error = speed_smooth - speed_ref
    if c[RlsInts.STARTED] == 1:  # first pair of samples: start the filters on them
        f[Rls.Y_FILTERED] = y
        f[Rls.PHI_FILTERED:Rls.PHI_FILTERED + N] = phi
        f[Rls.SPEED_ERROR_FILTERED] = speed_error
    f[Rls.Y_FILTERED] += a * (y - f[Rls.Y_FILTERED])
    f[Rls.SPEED_ERROR_FILTERED] += rls.settle_weight * (speed_error
                                                         - f[Rls.SPEED_ERROR_FILTERED])
    for j in range(N):
        f[Rls.PHI_FILTERED + j] += a * (phi[j] - f[Rls.PHI_FILTERED + j])
    c[RlsInts.STARTED] += 1
    if c[RlsInts.STARTED] <= rls.warmup_steps:
        return
    _track_settling(state, speed_ref, rls)
    if c[RlsInts.FROZEN] == 0:
        _full_update(state, rls.forgetting)
    else:
        _load_update(state, rls.load_random_walk / rls.output_noise**2)


@njit(cache=True)
def emf_scale(state, rls: RLSParams) -> float:
    """The EMF's scale against the nominal Ke, ``r = Ke/Ke_nominal``: the EMF speed over the
    angle's, each summed over :data:`EMF_SCALE_WINDOW_S` of settled speed after the freeze of J
    and B, then held (1 until the window is full).

    The EMF speed ``|ê|/(Ke_nominal·|f|)`` reads ``r`` times the speed the angle turns at, and
    the torque estimate ``Ke_nominal·f·i`` ``1/r`` times the torque, so the RLS finds ``J/r²``
    and ``B/r²``. While the speed changes the two speeds part for another reason (the EMF
    estimate's lag), so the scale is taken at a settled speed, and held (a later load would
    move it by the resistance's error times the current).
    """
    f, c = state.floats, state.ints
    if c[RlsInts.SCALE_SAMPLES] < rls.scale_steps or not f[Rls.ANGLE_SPEED_SUM] > 0.0:
        return 1.0
    low, high = EMF_SCALE_RANGE
    return min(max(f[Rls.EMF_SPEED_SUM] / f[Rls.ANGLE_SPEED_SUM], low), high)


@njit(cache=True)
def rls_restart(state) -> None:
    """After a hand-back to the start-up: keep θ, P and the freeze of J and B, and let
    :func:`rls_update` wait for the lock, then start its filters and settling test afresh."""
    c = state.ints
    c[RlsInts.RESTARTING] = 1
    c[RlsInts.LOCKED_STEPS] = 0
    c[RlsInts.SETTLED_STEPS] = 0


@njit(cache=True)
def _track_settling(state, speed_ref: float, rls: RLSParams) -> None:
    """Freeze J and B after the speed stayed within the band of a nonzero reference.

    The speed error is low-passed first (``rls.settle_weight``): with noisy current sensors
    the speed estimate's own noise can exceed the band, and a test on single samples would
    then never freeze, leaving J and B free to take up the next load step.
    """
    f, c = state.floats, state.ints
    band = rls.settle_band * abs(speed_ref)
    if speed_ref != 0.0 and abs(f[Rls.SPEED_ERROR_FILTERED]) <= band:
        c[RlsInts.SETTLED_STEPS] += 1
    else:
        c[RlsInts.SETTLED_STEPS] = 0
    if c[RlsInts.SETTLED_STEPS] >= rls.settle_steps:
        c[RlsInts.FROZEN] = 1


@njit(cache=True)
def _full_update(state, forgetting: float) -> None:
    """Eqs. (23)–(25) on all the parameters, element by element in the state array (the
    compiled loop allocates no array)."""
    f = state.floats
    phi, p_phi = Rls.PHI_FILTERED, Rls.P_PHI
    for j in range(N):
        total = 0.0
        for m in range(N):
            total += f[Rls.COVARIANCE + N * j + m] * f[phi + m]
        f[p_phi + j] = total
    denominator = forgetting
    error = f[Rls.Y_FILTERED]
    for j in range(N):
        denominator += f[phi + j] * f[p_phi + j]
        error -= f[phi + j] * f[Rls.THETA + j]
    for j in range(N):
        f[Rls.THETA + j] += f[p_phi + j] / denominator * error
    for j in range(N):
        gain = f[p_phi + j] / denominator
        for m in range(N):
            slot = Rls.COVARIANCE + N * j + m
            f[slot] = (f[slot] - gain * f[p_phi + m]) / forgetting


@njit(cache=True)
def _load_update(state, random_walk: float) -> None:
    """Track T_L/J alone (J, B and κ frozen), its covariance growing as a random walk."""
    f = state.floats
    phi_3 = f[Rls.PHI_FILTERED + 2]
    residual = f[Rls.Y_FILTERED]
    for j in range(N):
        residual -= f[Rls.PHI_FILTERED + j] * f[Rls.THETA + j]
    slot = Rls.COVARIANCE + (N + 1) * 2
    p_33 = f[slot] + random_walk
    gain = p_33 * phi_3 / (1.0 + phi_3 * p_33 * phi_3)
    f[Rls.THETA + 2] += gain * residual
    f[slot] = p_33 * (1.0 - gain * phi_3)
    if not math.isfinite(f[Rls.THETA + 2]):
        f[Rls.THETA + 2] = 0.0


def new_rls_part_state(params: RLSParams, signals: np.ndarray) -> RlsState:
    """:func:`new_rls_state` from the nominal shaft."""
    return new_rls_state(params.inertia, params.damping, params.torque_limit,
                         params.output_noise, params.emf_bias)


@njit(cache=True, inline=INLINE)
def rls_part_update(params, state, speed, speed_angle, torque_mean, speed_ref, speed_smooth,
                    emf, locked) -> None:
    """:func:`rls_update`."""
    rls_update(state, speed, speed_angle, torque_mean, speed_ref, speed_smooth, emf, locked,
               params)


@njit(cache=True, inline=INLINE)
def rls_part_estimates(params, state):
    """``(Ĵ, B̂, identified, r)``: the J and B of the drive's model (``J/r``, ``B/r``) once the
    updates have started, and the scale :func:`emf_scale` that makes them the motor's own."""
    c = state.ints
    inertia, damping, _ = rls_estimates(state)
    scale = emf_scale(state, params)
    return inertia * scale, damping * scale, c[RlsInts.STARTED] > 0, scale


@njit(cache=True, inline=INLINE)
def rls_part_restart(params, state) -> None:
    """:func:`rls_restart`."""
    rls_restart(state)


RLS = register(Part(
    kind="shaft", name="rls", params_type=RLSParams, build=build_rls,
    new_state=new_rls_part_state,
    functions={"update": rls_part_update, "estimates": rls_part_estimates,
               "restart": rls_part_restart},
))
