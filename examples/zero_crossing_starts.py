"""Zero-crossing starts
====================

Starts from standstill on zero-crossing detection: 12 rotor angles × 2 senses × 2 loads.

The six-step drive with ``control.position = "zero_crossing"`` (or ``"integration"``, with
``--position integration``; ``--reference half_dc`` compares the on-time sample with half the
link, zero crossing only) is started from rest at every
30° of the rotor's initial angle, forward and backward, unloaded and at a constant load, towards
the motor's rated speed. Prints how many runs the verdict calls ok, and the range of the times
at which the start-up handed over. Each motor runs at the PWM it needs (the EC 45 flat's 8 pole
pairs need 50 kHz at its rated speed, see ``tests/test_zero_crossing_drive.py``).

    python examples/zero_crossing_starts.py [--position integration] [--reference half_dc]
        [PRESET ...]
"""

import argparse

import numpy as np

import bldcsim
from bldcsim.control.supervisor import RUNNING

# preset: (PWM frequency [Hz], PWM mode, rated speed [rpm], load [N·m], run [s])
MOTORS = {
    "paper": (20e3, "high_side", 1500.0, 1.5, 1.2),
    "maxon_ec45_flat_24v": (50e3, "high_side", 5170.0, 0.0455, 1.6),
    "maxon_ec4pole32_48v": (20e3, "complementary", 5710.0, 0.167, 1.0),
}


def starts(preset: str, position: str, reference: str) -> tuple[int, int, list[float]]:
    """``(ok, runs, hand-over times [s])`` of the grid for one motor."""
    pwm_hz, mode, rated_rpm, load_nm, duration_s = MOTORS[preset]
    ok, runs, handovers = 0, 0, []
    for angle_deg in range(0, 360, 30):
        for sense in (1.0, -1.0):
            for load in (0.0, load_nm):
                result = bldcsim.simulate(bldcsim.load_config(preset, {
                    "control.sensorless": True, "control.position": position,
                    "observer.zero_crossing.reference": reference,
                    "control.commutation": "six_step", "control.pwm.frequency": pwm_hz,
                    "control.control_period": 1.0 / pwm_hz, "control.pwm.mode": mode,
                    "simulation.initial_angle_deg": float(angle_deg),
                    "reference.speed_rpm": sense * rated_rpm, "load.kind": "constant",
                    "load.torque": sense * load, "simulation.duration": duration_s,
                    "simulation.log_period": 1e-4}))
                runs += 1
                ok += result.status == "ok"
                frame = result.frame
                running = np.flatnonzero(frame["mode"].to_numpy() == RUNNING)
                if running.size:
                    handovers.append(float(frame.t.iloc[running[0]]))
    return ok, runs, handovers


def main(presets: list[str], position: str, reference: str) -> None:
    for preset in presets:
        ok, runs, handovers = starts(preset, position, reference)
        span = (f"hand-over at {min(handovers):.3f}–{max(handovers):.3f} s" if handovers
                else "no hand-over")
        print(f"{preset}: {ok}/{runs} ok, {span}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("presets", nargs="*", default=list(MOTORS))
    parser.add_argument("--position", default="zero_crossing",
                        choices=["zero_crossing", "integration"])
    parser.add_argument("--reference", default="virtual_neutral",
                        choices=["virtual_neutral", "half_dc"])
    args = parser.parse_args()
    main(args.presets, args.position, args.reference)
