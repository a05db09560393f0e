"""Engine speed: simulated seconds per wall second, against a solve_ivp baseline.

Run with ``make bench`` (or ``python benchmarks/bench_engine.py``). Prints, for the paper
drive (Tc = 20 µs, the plant advanced from event to event with its longest interval Tc):

- simulated seconds per wall second of the sensored and the sensorless drive after warm-up, and
  how a control period's time splits between the plant and the rest;
- the same with the longest plant interval (``simulation.step``) at 0.5, 1, 2, 5, 10 and 20 µs,
  sensored, sensorless and six-step PWM at 20 kHz on Hall sensors, with the deviation of each
  from the 0.5 µs run (final speed, RMS current, torque ripple): the accuracy the default
  buys;
- a ``scipy.integrate.solve_ivp`` (RK45, event-located diode turn-off) integration of the same
  plant under the same recorded switching, its rate and the ratio;
- the first run in a fresh numba cache (compile included) and the peak memory of a 2 s run,
  each measured in a fresh process, beside the floor the libraries set: a fresh process that
  imports bldcsim (numba, pandas and with it pyarrow) and makes one compiled call.

The machine is shared and noisy: compare ratios within one run rather than absolute times.
"""

import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

import bldcsim
from bldcsim.build import load_params, plant_params
from bldcsim.control.dtc import VECTOR_LEGS
from bldcsim.loads import load_torque
from bldcsim.model.faults import NO_OPEN_PHASES
from bldcsim.model.inverter import terminal_voltages
from bldcsim.model.machine import electromagnetic_torque, phase_emf, plant_interval
from bldcsim.model.mechanics import shaft_acceleration

DURATION_S = 1.0
# The sensored paper drive: at speed in 0.1 s, load step at 0.5 s, steady from 0.7 s.
SENSORED = {"control.sensorless": False, "load.time": 0.5, "simulation.duration": DURATION_S}
# The sensorless paper drive as the preset has it: load step at 1.0 s, steady from 1.2 s.
SENSORLESS = {"control.sensorless": True}
# Six-step PWM at 20 kHz (one control period a PWM period) on Hall sensors, sensored PI.
SIX_STEP = {**SENSORED, "control.commutation": "six_step", "sensors.position": "hall",
            "control.control_period": 50e-6}
STEADY_FROM_S = {"sensored": 0.7, "sensorless": 1.2, "six-step": 0.7}
BASELINE_WINDOW_S = (0.55, 0.60)  # loaded steady state, a few commutations
STEPS_US = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)


def _rate(overrides: dict, repeats: int = 3) -> tuple[float, bldcsim.Result]:
    settings = bldcsim.load_config("paper", overrides)
    bldcsim.simulate(settings)  # warm-up (compile or load the cache)
    best = math.inf
    for _ in range(repeats):
        started = time.perf_counter()
        result = bldcsim.simulate(settings)
        best = min(best, time.perf_counter() - started)
    return settings.simulation.duration / best, result


def _summary(result: bldcsim.Result, steady_from: float) -> tuple[float, float, float]:
    steady = result.frame[result.frame.t > steady_from]
    rms = math.sqrt((steady[["i_a", "i_b", "i_c"]] ** 2).to_numpy().mean())
    return result.metrics["final_speed_rpm"], rms, result.metrics["torque_ripple_pp_nm"]


def step_sweep(label: str, overrides: dict) -> None:
    print(f"{label}: longest plant interval | sim-s per wall-s | final speed dev | "
          "RMS current dev | ripple dev")
    reference = None
    for step_us in STEPS_US:
        rate, result = _rate({**overrides, "simulation.step": step_us * 1e-6})
        speed, rms, ripple = _summary(result, STEADY_FROM_S[label])
        if reference is None:
            reference = (speed, rms, ripple)
        deviations = [100 * (value / ref - 1) for value, ref in zip((speed, rms, ripple), reference,
                                                                    strict=True)]
        print(f"{step_us:6.1f} µs | {rate:8.1f} | {deviations[0]:+.4f} % | "
              f"{deviations[1]:+.3f} % | {deviations[2]:+.2f} %")


@njit
def _plant_only(state, legs, plant, steps, h):
    for _ in range(steps):
        state = plant_interval(state, legs, plant, 0.0, h, plant.dc_voltage,
                               NO_OPEN_PHASES).state
    return state


def cost_split() -> None:
    """Per control period: the plant's 20 µs interval alone against the whole loop."""
    settings = bldcsim.load_config("paper")
    plant = plant_params(settings)
    state = (4.0, -4.0, 0.0, 157.0, 0.0, 0.0)
    steps = 2_000_000
    _plant_only(state, (1, -1, 0), plant, 10, 20e-6)
    started = time.perf_counter()
    _plant_only(state, (1, -1, 0), plant, steps, 20e-6)
    plant_s = (time.perf_counter() - started) / steps
    for label, overrides in (("sensored", SENSORED), ("sensorless", SENSORLESS)):
        rate, _ = _rate(overrides)
        period_s = 20e-6 / rate
        print(f"{label}: {rate:.1f} sim-s per wall-s; per 20 µs control period "
              f"{period_s * 1e6:.2f} µs = plant {plant_s * 1e6:.2f} µs + controller, sensors "
              f"and recorder {(period_s - plant_s) * 1e6:.2f} µs")


def _baseline_rhs(plant, legs, torque_l, blocked):
    motor = plant.motor

    def rhs(_t, y):
        i_a, i_b, i_c, omega, theta = y
        shapes, emf = phase_emf(plant, omega, theta)
        currents = (0.0 if blocked[0] else i_a, 0.0 if blocked[1] else i_b,
                    0.0 if blocked[2] else i_c)
        v, v_n, floating = terminal_voltages(legs, currents, emf, plant.dc_voltage,
                                             plant.diode_drop, NO_OPEN_PHASES,
                                             (motor.inductance_s,) * 3, motor.resistance,
                                             plant.on_resistance)
        di = [0.0 if floating[x] else
              (v[x] - v_n - emf[x] - motor.resistance * currents[x]) / motor.inductance_s
              for x in range(3)]
        torque = electromagnetic_torque(motor.ke, shapes, currents)
        alpha = shaft_acceleration(torque, torque_l, omega, motor.inertia, motor.damping)
        return [di[0], di[1], di[2], alpha, omega]
    return rhs


def baseline() -> None:
    window = {**SENSORED, "simulation.duration": BASELINE_WINDOW_S[1]}
    settings = bldcsim.load_config("paper", window)
    result = bldcsim.simulate(settings)
    plant, load = plant_params(settings), load_params(settings)
    frame = result.frame
    tc = settings.control.control_period
    start = frame.index[frame.t >= BASELINE_WINDOW_S[0]][0]
    row = frame.loc[start]
    y = np.array([row.i_a, row.i_b, row.i_c, row.speed_rpm * math.pi / 30, row.theta_e])
    vectors = frame.vector.to_numpy()[start:]  # one row per control period (log = Tc)
    started = time.perf_counter()
    t = row.t
    for vector in vectors[:-1]:
        legs = tuple(int(v) for v in VECTOR_LEGS[vector - 1])
        torque_l = load_torque(t, y[3], load)
        t_end = t + tc
        while t < t_end - 1e-12:
            blocked = tuple(legs[x] == 0 and y[x] == 0.0 for x in range(3))
            events = []
            for x in range(3):
                if legs[x] == 0 and y[x] != 0.0:
                    def crossing(_t, state, x=x):
                        return state[x]
                    crossing.terminal = True
                    events.append(crossing)
            sol = solve_ivp(_baseline_rhs(plant, legs, torque_l, blocked), (t, t_end), y,
                            method="RK45", rtol=1e-8, atol=1e-9, events=events or None)
            y = sol.y[:, -1].copy()
            t = sol.t[-1]
            for x in range(3):
                if legs[x] == 0 and abs(y[x]) < 1e-7:
                    y[x] = 0.0
    wall = time.perf_counter() - started
    simulated = t - row.t
    end = frame.loc[start + len(vectors) - 1]
    speed_gap = abs(y[3] * 30 / math.pi - end.speed_rpm)
    rate_base = simulated / wall
    rate_engine, _ = _rate(SENSORED)
    print(f"solve_ivp baseline: {rate_base:.4f} sim-s per wall-s over {simulated * 1e3:.0f} ms "
          f"(end speed differs from bldcsim by {speed_gap:.3f} rpm)")
    print(f"bldcsim / solve_ivp: {rate_engine / rate_base:.0f}x")


# Peak memory from the kernel's VmHWM of the fresh process: ru_maxrss would carry over the
# resident size of the parent it was forked from.
FRESH_RUN = """
import json, re, sys, time
from pathlib import Path
started = time.perf_counter()
import bldcsim
result = bldcsim.simulate(bldcsim.load_config("paper", {"simulation.duration": float(sys.argv[1]),
                                                        "control.speed_controller": "mmras"}))
peak_kb = int(re.search(r"VmHWM:\\s+(\\d+)", Path("/proc/self/status").read_text()).group(1))
print(json.dumps({"wall_s": time.perf_counter() - started, "peak_rss_mb": peak_kb / 1024}))
"""


FLOOR = """
import json, re
from pathlib import Path
import bldcsim
from bldcsim.emf_shapes import wrap_angle
wrap_angle(1.0)
peak_kb = int(re.search(r"VmHWM:\\s+(\\d+)", Path("/proc/self/status").read_text()).group(1))
print(json.dumps({"peak_rss_mb": peak_kb / 1024}))
"""


def fresh_process(duration: float, cache: str, script: str = FRESH_RUN) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    done = subprocess.run([sys.executable, "-c", script, str(duration)], capture_output=True,
                          text=True, env=env, check=True)
    return json.loads(done.stdout)


def first_run_and_memory() -> None:
    with tempfile.TemporaryDirectory() as cache:
        cold = fresh_process(1.0, cache)
        warm = fresh_process(1.0, cache)
        two = fresh_process(2.0, cache)
        floor = fresh_process(0.0, cache, FLOOR)
    print(f"first run, empty cache (compile + 1 s sensorless MMRAS): {cold['wall_s']:.1f} s, "
          f"peak memory {cold['peak_rss_mb']:.0f} MB")
    print(f"second run, warm cache (import + 1 s simulated): {warm['wall_s']:.1f} s")
    print(f"peak memory of a 2 s run with default logging, warm cache: "
          f"{two['peak_rss_mb']:.0f} MB; the libraries' floor (import and one compiled call): "
          f"{floor['peak_rss_mb']:.0f} MB, so the run's own share is "
          f"{two['peak_rss_mb'] - floor['peak_rss_mb']:.0f} MB")


if __name__ == "__main__":
    cost_split()
    step_sweep("sensored", SENSORED)
    step_sweep("sensorless", SENSORLESS)
    step_sweep("six-step", SIX_STEP)
    baseline()
    first_run_and_memory()
