"""``BldcEnv``: a Gymnasium environment on bldcsim's plant, sensors and drive.

The agent takes the place of one part of the scenario's drive (:mod:`bldcsim.control.external`):

- ``action="torque_reference"``: the speed law. One torque reference (N·m, within the torque
  limit) per speed-loop period; the drive's position source, start-up and commutation stage
  work below it.
- ``action="switch_states"``: the commutation stage. One of seven voltage vectors per control
  period: 0 opens every leg, 1 … 6 are Table I's V1 … V6 (as in a learned DTC).
- ``action="duty"``: the six-step stage's current loop. A duty in [−1, 1] per PWM period (the
  control period, ``1/control.pwm.frequency``): the stage conducts the pair that motors in the
  duty's sense in the position source's sector, chopped in ``control.pwm.mode`` for the duty's
  magnitude.

In a sensorless scenario the start-up runs first (``mode`` in ``info``): it aligns the rotor with
legs of its own choosing, then runs it up on the commutation stage at its own torque; a
``torque_reference`` agent's actions count from the hand-over on, a commutation agent's from the
run-up on.

The observation is what the drive measures at the instant the action is taken, with declared
bounds (values beyond them are clipped; the over-current trip opens the legs before a current
gets there): the three phase currents (A), the three terminal voltages to the negative rail
(V, means over the last control period), the DC link (V), the speed reference (mechanical
rad/s), for ``torque_reference`` the speed the drive's position source estimates (0 while it
has none), and where the scenario reads a position sensor its reading (encoder: mechanical
rad in [0, 2π); Hall sensors: the code 0 … 7). :attr:`BldcEnv.observation_names` names the
entries. The plant's truth is only in ``info``.

The reward is ``−(w_speed·((ω* − ω)/ω₀)² + w_current·Σi²/(2·I₀²))`` after each step, from the
true speed ω, the reference ω*, the no-load speed ``ω₀ = V_dc/(2·Ke)`` and the current ``I₀``
of the torque limit, or any ``reward(obs, action, info) -> float``. An episode is terminated
when a protection trips or the run diverges, truncated at the scenario's duration. A real
drive has an over-current trip: where the scenario sets none, the environment sets
``protection.trip_current`` to twice ``I₀``.

``reset(seed=…)`` is reproducible: the sensors' noise seed is drawn from it, and, where the
ranges are given, the initial rotor angle and the load torque. :meth:`BldcEnv.result` gives the
episode as a :class:`bldcsim.results.Result` (frame, metrics, verdict), :meth:`BldcEnv.save` writes
it as a run folder.

Registered ids (``import bldcsim.env`` first, or ``gymnasium.make("bldcsim.env:<id>")``):
``bldcsim/Paper-v0`` (the paper's sensorless drive, the agent its speed law),
``bldcsim/PaperSwitchStates-v0`` (the paper's motor with an encoder, the agent its commutation
stage) and ``bldcsim/PaperSixStep-v0`` (the paper's motor on Hall sensors, six-step PWM at
20 kHz, the agent its duty).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as error:
    raise ImportError(f'bldcsim.env needs gymnasium, the gym extra ({error}): '
                      'pip install "bldcsim[gym]"') from error

from bldcsim.build import controller_params
from bldcsim.config import ConfigError, Settings
from bldcsim.control.external import ACTIONS, VECTORS, attach, building, detach
from bldcsim.control.parts import part_of
from bldcsim.control.protection import PROTECTION_NAMES, PROTECTION_NONE
from bldcsim.engine import STATUS_OK
from bldcsim.model.sensors import EncoderSensor, HallSensors
from bldcsim.numba_internals import bound
from bldcsim.paused_loop import (
    CURRENTS,
    MODE,
    POSITION,
    PROTECTION_CODE,
    SAMPLED,
    SPEED,
    SPEED_EST,
    SPEED_REF,
    THETA_M,
    TORQUE,
    V_DC,
    look,
    new_view,
)
from bldcsim.results import Result
from bldcsim.run_folder import prepare_folder, write_run
from bldcsim.scenarios import load_config
from bldcsim.simulation import CompiledRun, with_external_part

Reward = Callable[[np.ndarray, Any, dict], float]

ENVIRONMENTS = {
    "bldcsim/Paper-v0": {"scenario": "paper", "action": "torque_reference"},
    "bldcsim/PaperSwitchStates-v0": {"scenario": "paper", "action": "switch_states",
                                     "overrides": {"control.sensorless": False}},
    "bldcsim/PaperSixStep-v0": {"scenario": "paper", "action": "duty", "overrides": {
        "control.sensorless": False, "sensors.position": "hall", "control.pwm.frequency": 20e3,
        "control.control_period": 50e-6}},
}
"""The registered ids and their arguments."""

CURRENT_BOUND_SHARE = 3.0  # current bound, in trip currents
VOLTAGE_BOUND_SHARE = 3.0  # voltage bound, in DC-link voltages
SPEED_BOUND_SHARE = 3.0  # speed bound, in no-load speeds
TRIP_SHARE = 2.0  # the trip current set where the scenario has none, in I₀
POSITION_BOUNDS = {"theta_m_rad": 2.0 * math.pi, "hall_code": 7.0}  # from 0


class _HeldAction:
    """The controller the compiled loop calls: it returns the agent's latest action."""

    def __init__(self, action: str, settling: Callable[[float, float, float], float] | None):
        self.action = action
        self.held: float | int = 0 if action == "switch_states" else 0.0
        self._settling = settling

    def reset(self, info: dict) -> None:
        """Nothing to forget: the agent decides."""

    def step(self, inputs) -> float | int:
        return self.held

    def settling_time(self, inertia: float, damping: float, tolerance_pct: float) -> float:
        """The allowance of the scenario's own speed law (the one the agent replaces)."""
        if self._settling is None:
            raise ConfigError("verdict.settling_time: the scenario's speed law states no "
                              "settling time; set the allowance [s]")
        return self._settling(inertia, damping, tolerance_pct)


class BldcEnv(gymnasium.Env):
    """A BLDC drive of a bldcsim scenario with the agent as one of its parts.

    Parameters
    ----------
    scenario : str or path
        A preset name or a scenario file (:func:`bldcsim.load_config`).
    action : str
        ``"torque_reference"``, ``"switch_states"`` or ``"duty"`` (module docstring).
    overrides : mapping, optional
        Settings by dotted path, as for :func:`bldcsim.load_config`.
    reward : callable, optional
        ``reward(obs, action, info) -> float`` in place of the default.
    speed_weight, current_weight : float
        The default reward's weights.
    initial_angle_deg : (float, float), optional
        Draw the initial rotor angle (mechanical degrees) uniformly from this range on reset.
    load_torque_nm : (float, float), optional
        Draw the load torque (``load.torque``) uniformly from this range on reset.

    Raises
    ------
    ConfigError
        On a bad scenario, setting or argument.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path = "paper", action: str = "torque_reference",
                 overrides: Mapping[str, object] | None = None, *, reward: Reward | None = None,
                 speed_weight: float = 1.0, current_weight: float = 0.1,
                 initial_angle_deg: tuple[float, float] | None = None,
                 load_torque_nm: tuple[float, float] | None = None) -> None:
        if action not in ACTIONS:
            raise ConfigError(f"action: {action!r} is not one of {', '.join(ACTIONS)}")
        for name, span in (("initial_angle_deg", initial_angle_deg),
                           ("load_torque_nm", load_torque_nm)):
            if span is not None and not (len(span) == 2 and span[0] <= span[1]):
                raise ConfigError(f"{name}: {span!r} is not a range (low, high)")
        self.action_kind = action
        self._reward, self._weights = reward, (speed_weight, current_weight)
        self._angle_range, self._load_range = initial_angle_deg, load_torque_nm
        base = load_config(scenario, overrides)
        self._agent = _HeldAction(action, _settling_of(base))
        self._key = attach(self._agent)
        self._base = with_external_part(_with_trip(base), self._agent)
        self._run = self._build(self._base)
        c, motor = self._base.control, self._base.control.motor.resolve(self._base.motor)
        self._steps_per_action = (self._run.control.speed_steps
                                  if action == "torque_reference" else 1)
        self.action_period_s = self._steps_per_action * c.control_period
        """Simulated time one step advances, s."""
        self._speed_scale = self._base.inverter.dc_voltage / (2.0 * motor.ke)
        self._current_scale = c.torque_limit / (2.0 * motor.ke)
        self.observation_names = self._observation_names()
        self._entries = self._observation_entries()
        self.observation_space = self._observation_bounds()
        self.action_space = {
            "switch_states": spaces.Discrete(VECTORS),
            "torque_reference": spaces.Box(-c.torque_limit, c.torque_limit, (1,), np.float64),
            "duty": spaces.Box(-1.0, 1.0, (1,), np.float64)}[action]

    # --- gymnasium ---------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        """Start an episode: the scenario's initial state, with the drawn angle and load."""
        super().reset(seed=seed)
        raw = self._base.model_dump()
        raw["sensors"]["seed"] = int(self.np_random.integers(0, 2**31 - 1))
        if self._angle_range is not None:
            raw["simulation"]["initial_angle_deg"] = float(self.np_random.uniform(
                *self._angle_range))
        if self._load_range is not None:
            raw["load"]["torque"] = float(self.np_random.uniform(*self._load_range))
        self._run = self._build(Settings.model_validate(raw))
        self._run.advance(0)  # the first instant's samples
        self._refresh()
        return self._observation(), self._info()

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Hold ``action`` for one action period and advance the drive over it."""
        if self._run.done:
            raise RuntimeError("step() after the episode ended: call reset()")
        self._agent.held = self._held(action)
        self._run.advance(self._run.step + self._steps_per_action)
        self._refresh()
        obs, info = self._observation(), self._info()
        terminated = info["protection"] != "none" or info["diverged"]
        truncated = not terminated and self._run.step >= self._run.steps
        reward = (self._default_reward(info) if self._reward is None
                  else float(self._reward(obs, action, info)))
        return obs, reward, terminated, truncated, info

    def _held(self, action) -> float | int:
        """The action as the compiled loop takes it: a vector number, or a torque or duty
        (clipped into the box).

        Raises
        ------
        ValueError
            If it is not one.
        """
        if self.action_kind == "switch_states":
            if isinstance(action, bool) or not (isinstance(action, int | np.integer) or (
                    isinstance(action, np.ndarray) and action.shape == ()
                    and np.issubdtype(action.dtype, np.integer))) or not 0 <= action < VECTORS:
                raise ValueError(f"action {action!r}: not a voltage vector 0 … {VECTORS - 1}")
            return int(action)
        value = np.asarray(action, dtype=np.float64).reshape(-1)
        if value.shape != (1,) or not math.isfinite(value[0]):
            what = "torque reference [N*m]" if self.action_kind == "torque_reference" else "duty"
            raise ValueError(f"action {action!r}: not one finite {what}")
        return float(np.clip(value[0], self.action_space.low[0], self.action_space.high[0]))

    def close(self) -> None:
        detach(self._key)

    def __del__(self) -> None:
        key = getattr(self, "_key", None)
        if key is not None:
            detach(key)

    # --- the episode as a run ------------------------------------------------------------------

    def result(self) -> Result:
        """The episode so far: its logged frame, metrics and verdict."""
        with building(self._key):  # (the verdict asks the speed law for its settling time)
            return self._run.result()

    def save(self, folder: str | Path) -> Path:
        """Write the episode as a run folder (config, metrics, time series, figures, report);
        return the folder."""
        path = prepare_folder(Path(folder))
        with building(self._key):
            write_run(self._run.settings, {self._run.settings.control.speed_controller:
                                           self.result()}, path)
        return path

    # --- inside --------------------------------------------------------------------------------

    def _build(self, settings: Settings) -> CompiledRun:
        """The run of ``settings``, and the view of it that each step refreshes."""
        with building(self._key):
            run = CompiledRun(settings)
        self._look = new_view()
        args = (run.loop, run.plant, run.sensors, run.faults, run.control, run.tables,
                run.sim.period, self._look)
        looker = bound(look, 0, *args)
        self._refresh = lambda: looker(run.step, *args)
        return run

    def _observation_names(self) -> list[str]:
        names = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "v_dc", "speed_ref_rad_s"]
        if self.action_kind == "torque_reference":
            names.append("speed_est_rad_s")
        position = self._run.sensors.position
        if isinstance(position, EncoderSensor):
            names.append("theta_m_rad")
        elif isinstance(position, HallSensors):
            names.append("hall_code")
        return names

    def _observation_bounds(self) -> spaces.Box:
        s = self._base
        current = CURRENT_BOUND_SHARE * s.protection.trip_current
        voltage = VOLTAGE_BOUND_SHARE * s.inverter.dc_voltage
        speed = SPEED_BOUND_SHARE * self._speed_scale
        bounds = {"i_a": current, "i_b": current, "i_c": current, "v_a": voltage,
                  "v_b": voltage, "v_c": voltage, "v_dc": voltage, "speed_ref_rad_s": speed,
                  "speed_est_rad_s": speed}
        low = [0.0 if name in POSITION_BOUNDS else -bounds[name]
               for name in self.observation_names]
        high = [POSITION_BOUNDS.get(name) or bounds[name] for name in self.observation_names]
        return spaces.Box(np.array(low), np.array(high), dtype=np.float64)

    def _observation_entries(self) -> np.ndarray:
        """Where each observation is in the view (:mod:`bldcsim.paused_loop`)."""
        entries = [SAMPLED + j for j in range(6)] + [V_DC, SPEED_REF]
        if self.action_kind == "torque_reference":
            entries.append(SPEED_EST)
        if len(entries) < len(self.observation_names):
            entries.append(POSITION)
        return np.array(entries)

    def _observation(self) -> np.ndarray:
        obs = self._look[self._entries]
        obs[np.isnan(obs)] = 0.0
        return np.minimum(np.maximum(obs, self.observation_space.low),
                          self.observation_space.high)

    def _info(self) -> dict:
        look = self._look.tolist()
        protection = int(look[PROTECTION_CODE])
        return {
            "time_s": self._run.step * self._run.sim.period,
            "speed_rad_s": look[SPEED],
            "speed_ref_rad_s": look[SPEED_REF],
            "theta_m_rad": look[THETA_M],
            "currents_a": (look[CURRENTS], look[CURRENTS + 1], look[CURRENTS + 2]),
            "torque_nm": look[TORQUE],
            "mode": int(look[MODE]) if math.isfinite(look[MODE]) else -1,
            "protection": ("none" if protection == PROTECTION_NONE
                           else PROTECTION_NAMES[protection]),
            "diverged": self._run.status != STATUS_OK,
        }

    def _default_reward(self, info: dict) -> float:
        w_speed, w_current = self._weights
        speed_error = (info["speed_ref_rad_s"] - info["speed_rad_s"]) / self._speed_scale
        i_a, i_b, i_c = info["currents_a"]
        current = (i_a * i_a + i_b * i_b + i_c * i_c) / (2.0 * self._current_scale**2)
        return -(w_speed * speed_error**2 + w_current * current)


def _with_trip(settings: Settings) -> Settings:
    """The settings with an over-current trip, at :data:`TRIP_SHARE` times the current of the
    torque limit where they set none."""
    if settings.protection.trip_current is not None:
        return settings
    raw = settings.model_dump()
    ke = settings.control.motor.resolve(settings.motor).ke
    raw["protection"]["trip_current"] = TRIP_SHARE * settings.control.torque_limit / (2.0 * ke)
    return Settings.model_validate(raw)


def _settling_of(settings: Settings) -> Callable[[float, float, float], float] | None:
    """The settling time of the scenario's own speed law on a shaft, or None if it states
    none."""
    law = controller_params(settings).speed_law
    settling = part_of(law).settling_time
    if settling is None:
        return None
    return lambda inertia, damping, tolerance: settling(law, inertia, damping, tolerance)


def make_registered(environment: str, **kwargs: Any) -> BldcEnv:
    """The environment registered as ``environment`` (:data:`ENVIRONMENTS`), its arguments
    replaced by ``kwargs`` where given, and its overrides updated by theirs."""
    arguments = {**ENVIRONMENTS[environment], **kwargs}
    arguments["overrides"] = {**ENVIRONMENTS[environment].get("overrides", {}),
                              **(kwargs.get("overrides") or {})}
    return BldcEnv(**arguments)


for _id in ENVIRONMENTS:
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point="bldcsim.env:make_registered",
                           kwargs={"environment": _id})
