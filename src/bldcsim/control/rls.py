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

# Layout of the RLS state array.
N = 4  # parameters: B/J, 1/J, T_L/J, κ
THETA = 0  # N values
COVARIANCE = THETA + N  # N×N, row-major
Y_FILTERED = COVARIANCE + N * N
PHI_FILTERED = Y_FILTERED + 1  # N values
SPEED_PREV = PHI_FILTERED + N
TORQUE_PREV = SPEED_PREV + 1
STARTED = TORQUE_PREV + 1
FROZEN = STARTED + 1
SETTLED_STEPS = FROZEN + 1
SPEED_ERROR_FILTERED = SETTLED_STEPS + 1
LOCKED_STEPS = SPEED_ERROR_FILTERED + 1
RESTARTING = LOCKED_STEPS + 1  # 1 from a hand-back to the start-up until the observer locks
EMF_SPEED_SUM = RESTARTING + 1  # Σ|EMF speed| over the settled periods of the scale's window
ANGLE_SPEED_SUM = EMF_SPEED_SUM + 1  # Σ|the angle's speed| over the same periods
SCALE_SAMPLES = ANGLE_SPEED_SUM + 1  # settled speed periods in the window so far
P_PHI = SCALE_SAMPLES + 1  # N values: P·φ of the latest full update
RLS_STATE_SIZE = P_PHI + N
EMF_SCALE_RANGE = (0.5, 2.0)  # the EMF's scale against the nominal Ke is taken within this
EMF_SCALE_WINDOW_S = 0.09  # settled time after the freeze the scale is the mean over


def new_rls_state(inertia: float, damping: float, torque_limit: float,
                  output_noise: float, emf_bias: float) -> np.ndarray:
    """Start from the controller's nominal J and B, no load, no EMF bias.

    RLS with unit weights treats ``P`` as the parameter covariance in units of the output noise
    variance, so the prior covariance is divided by ``output_noise²`` (rad/s²)². The prior
    standard deviations are 100 % of the nominal B/J (at least 0.1 s⁻¹, so that a zero nominal B
    can still be learnt) and of 1/J, the torque limit's T/J for T_L/J, and ``emf_bias``
    (rad/s per N·m) for κ.
    """
    state = np.zeros(RLS_STATE_SIZE)
    state[THETA:THETA + N] = (damping / inertia, 1.0 / inertia, 0.0, 0.0)
    scales = (max(damping / inertia, 0.1), 1.0 / inertia, torque_limit / inertia, emf_bias)
    for j in range(N):
        state[COVARIANCE + (N + 1) * j] = (scales[j] / output_noise) ** 2
    return state


@njit(cache=True)
def rls_estimates(state) -> tuple[float, float, float]:
    """``(Ĵ, B̂, T̂_L)`` from θ."""
    theta_2 = max(state[THETA + 1], 1e-12)
    return 1.0 / theta_2, state[THETA] / theta_2, state[THETA + 2] / theta_2


@njit(cache=True)
def rls_update(state, speed: float, speed_angle: float, torque_mean: float, speed_ref: float,
               speed_smooth: float, emf: float, locked: bool, rls: RLSParams) -> None:
    """One update at a speed-loop instant.

    Parameters
    ----------
    state : float array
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
    if state[STARTED] == 0.0 or state[RESTARTING] > 0.0:
        state[LOCKED_STEPS] = state[LOCKED_STEPS] + 1.0 if emf > rls.start_emf and locked else 0.0
        if state[LOCKED_STEPS] >= rls.lock_steps:
            state[STARTED] = 1.0
            state[RESTARTING] = 0.0
            state[SPEED_PREV] = speed
            state[TORQUE_PREV] = torque_mean
        return
    a = rls.filter_weight
    if (state[FROZEN] > 0.0 and state[SETTLED_STEPS] >= rls.settle_steps
            and state[SCALE_SAMPLES] < rls.scale_steps):
        state[EMF_SPEED_SUM] += abs(speed)
        state[ANGLE_SPEED_SUM] += abs(speed_angle)
        state[SCALE_SAMPLES] += 1.0
    y = (speed - state[SPEED_PREV]) / rls.period
    phi = (-0.5 * (speed + state[SPEED_PREV]), 0.5 * (torque_mean + state[TORQUE_PREV]), -1.0,
           (torque_mean - state[TORQUE_PREV]) / rls.period)
    state[SPEED_PREV] = speed
    state[TORQUE_PREV] = torque_mean
    speed_error = speed_smooth - speed_ref
    if state[STARTED] == 1.0:  # first pair of samples: start the filters on them
        state[Y_FILTERED] = y
        state[PHI_FILTERED:PHI_FILTERED + N] = phi
        state[SPEED_ERROR_FILTERED] = speed_error
    state[Y_FILTERED] += a * (y - state[Y_FILTERED])
    state[SPEED_ERROR_FILTERED] += rls.settle_weight * (speed_error
                                                         - state[SPEED_ERROR_FILTERED])
    for j in range(N):
        state[PHI_FILTERED + j] += a * (phi[j] - state[PHI_FILTERED + j])
    state[STARTED] += 1.0
    if state[STARTED] <= rls.warmup_steps:
        return
    _track_settling(state, speed_ref, rls)
    if state[FROZEN] == 0.0:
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
    if state[SCALE_SAMPLES] < rls.scale_steps or not state[ANGLE_SPEED_SUM] > 0.0:
        return 1.0
    low, high = EMF_SCALE_RANGE
    return min(max(state[EMF_SPEED_SUM] / state[ANGLE_SPEED_SUM], low), high)


@njit(cache=True)
def rls_restart(state) -> None:
    """After a hand-back to the start-up: keep θ, P and the freeze of J and B, and let
    :func:`rls_update` wait for the lock, then start its filters and settling test afresh."""
    state[RESTARTING] = 1.0
    state[LOCKED_STEPS] = 0.0
    state[SETTLED_STEPS] = 0.0


@njit(cache=True)
def _track_settling(state, speed_ref: float, rls: RLSParams) -> None:
    """Freeze J and B after the speed stayed within the band of a nonzero reference.

    The speed error is low-passed first (``rls.settle_weight``): with noisy current sensors
    the speed estimate's own noise can exceed the band, and a test on single samples would
    then never freeze, leaving J and B free to take up the next load step.
    """
    band = rls.settle_band * abs(speed_ref)
    if speed_ref != 0.0 and abs(state[SPEED_ERROR_FILTERED]) <= band:
        state[SETTLED_STEPS] += 1.0
    else:
        state[SETTLED_STEPS] = 0.0
    if state[SETTLED_STEPS] >= rls.settle_steps:
        state[FROZEN] = 1.0


@njit(cache=True)
def _full_update(state, forgetting: float) -> None:
    """Eqs. (23)–(25) on all the parameters, element by element in the state array (the
    compiled loop allocates no array)."""
    phi, p_phi = PHI_FILTERED, P_PHI
    for j in range(N):
        total = 0.0
        for m in range(N):
            total += state[COVARIANCE + N * j + m] * state[phi + m]
        state[p_phi + j] = total
    denominator = forgetting
    error = state[Y_FILTERED]
    for j in range(N):
        denominator += state[phi + j] * state[p_phi + j]
        error -= state[phi + j] * state[THETA + j]
    for j in range(N):
        state[THETA + j] += state[p_phi + j] / denominator * error
    for j in range(N):
        gain = state[p_phi + j] / denominator
        for m in range(N):
            slot = COVARIANCE + N * j + m
            state[slot] = (state[slot] - gain * state[p_phi + m]) / forgetting


@njit(cache=True)
def _load_update(state, random_walk: float) -> None:
    """Track T_L/J alone (J, B and κ frozen), its covariance growing as a random walk."""
    phi_3 = state[PHI_FILTERED + 2]
    residual = state[Y_FILTERED]
    for j in range(N):
        residual -= state[PHI_FILTERED + j] * state[THETA + j]
    slot = COVARIANCE + (N + 1) * 2
    p_33 = state[slot] + random_walk
    gain = p_33 * phi_3 / (1.0 + phi_3 * p_33 * phi_3)
    state[THETA + 2] += gain * residual
    state[slot] = p_33 * (1.0 - gain * phi_3)
    if not math.isfinite(state[THETA + 2]):
        state[THETA + 2] = 0.0


def new_rls_part_state(params: RLSParams, signals: np.ndarray) -> np.ndarray:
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
    inertia, damping, _ = rls_estimates(state)
    scale = emf_scale(state, params)
    return inertia * scale, damping * scale, state[STARTED] > 0.0, scale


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
