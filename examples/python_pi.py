"""A PI speed law in Python
========================

The PI speed law written in Python, driving the paper's sensorless drive.

``bldcsim.simulate(settings, controller=PythonPI(...))`` asks the Python object for the torque
reference at each speed-loop instant, with the inputs the compiled PI gets
(:class:`bldcsim.control.external.SpeedLawInputs`); the plant, the sensors, the observer, the
start-up and the DTC below it stay compiled. Prints how far the two runs' speeds are apart
(they should be equal) and what each costs.

Run: ``python examples/python_pi.py``
"""

import time

import numpy as np

import bldcsim
from bldcsim.build import controller_params
from bldcsim.control.speed_pi import PIParams, pi_settling_time


class PythonPI:
    """The PI with conditional-integration anti-windup (paper-notes §6), as the compiled one.

    Parameters
    ----------
    params : PIParams
        Its gains (``controller_params(settings).speed_law`` for the scenario's own).
    """

    action = "torque_reference"

    def __init__(self, params: PIParams) -> None:
        self.params = params
        self.integral = 0.0  # N·m
        self.calls = 0

    def reset(self, info: dict) -> None:
        """At power-up and whenever the drive restarts its speed loop: an empty integrator."""
        self.integral = 0.0

    def settling_time(self, inertia: float, damping: float, tolerance_pct: float) -> float:
        """The verdict's allowance after a change, s: that of the compiled PI's gains."""
        return pi_settling_time(self.params, inertia, damping, tolerance_pct)

    def step(self, x) -> float:
        """The torque reference, N·m, for the speed-law inputs ``x``."""
        self.calls += 1
        kp, ki = self.params.kp, self.params.ki
        error = x.speed_reference_rad_s - x.speed_estimate_rad_s
        unsaturated = kp * error + self.integral
        saturated = ((unsaturated > x.torque_max_nm and error > 0.0)
                     or (unsaturated < x.torque_min_nm and error < 0.0))
        if not (self.params.anti_windup and saturated):
            self.integral += ki * error * x.period_s
        return min(max(kp * error + self.integral, x.torque_min_nm), x.torque_max_nm)


def main() -> None:
    settings = bldcsim.load_config("paper")
    bldcsim.simulate(settings)  # compile both before timing
    law = PythonPI(controller_params(settings).speed_law)
    bldcsim.simulate(settings, controller=law)
    started = time.perf_counter()
    compiled = bldcsim.simulate(settings)
    compiled_s = time.perf_counter() - started
    law = PythonPI(controller_params(settings).speed_law)
    started = time.perf_counter()
    python = bldcsim.simulate(settings, controller=law)
    python_s = time.perf_counter() - started
    a, b = compiled.frame.speed_rpm.to_numpy(), python.frame.speed_rpm.to_numpy()
    print(f"verdicts: compiled {compiled.status}, Python {python.status}")
    print(f"largest speed difference: {np.max(np.abs(a - b)):.3g} rpm over {len(a)} samples")
    print(f"final speed {b[-1]:.2f} rpm; the Python law was asked {law.calls} times")
    print(f"wall time of the {settings.simulation.duration} s run: compiled {compiled_s:.2f} s, "
          f"Python law {python_s:.2f} s")


if __name__ == "__main__":
    main()
