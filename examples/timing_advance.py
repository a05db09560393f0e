"""Timing advance
==============

Timing advance on the maxon EC 45 flat: the top speed under rated load against the advance.

The 16-pole EC 45 flat (24 V) at full duty — six-step PWM at 20 kHz on Hall sensors, a speed
reference beyond its reach — under its rated 91.1 mN·m, for ``control.pwm.advance_deg`` from 0°
to 55°. At its rated speed ``ω·L/R`` is about 1.7: the current of a phase needs a fair part of a
sector to build up after its commutation, and commutating earlier gives it that time. Prints the
top speed for each advance beside the datasheet's ideal line (``U = 2·R·I + 2·Ke·ω``, the
friction included), and writes ``docs/figures/timing_advance.png``.

    python examples/timing_advance.py [OUT.png]
"""

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import bldcsim  # noqa: E402

RATED_TORQUE_NM = 0.0911
ADVANCES_DEG = np.arange(0.0, 56.0, 5.0)
SETTINGS = {"control.sensorless": False, "sensors.position": "hall",
            "control.commutation": "six_step", "control.control_period": 5e-5,
            "reference.speed_rpm": 9000.0, "load.kind": "constant", "load.torque": RATED_TORQUE_NM,
            "simulation.initial_speed_rpm": 5000.0, "reference.initial_speed_rpm": 9000.0,
            "simulation.duration": 0.4, "control.torque_limit": 0.27}


def ideal_speed_rpm(settings) -> float:
    """The ideal line's speed at the rated torque: ``U = 2·R·I + 2·Ke·ω`` with
    ``2·Ke·I = T + B·ω``."""
    m, u = settings.motor, settings.inverter.dc_voltage
    kt = 2.0 * m.ke
    omega = (u - 2.0 * m.resistance * RATED_TORQUE_NM / kt) / (kt + 2.0 * m.resistance
                                                                * m.damping / kt)
    return omega * 30.0 / math.pi


def main(out: Path) -> None:
    speeds = []
    for advance in ADVANCES_DEG:
        result = bldcsim.simulate(bldcsim.load_config("maxon_ec45_flat_24v", SETTINGS | {
            "control.pwm.advance_deg": float(advance)}))
        speeds.append(result.metrics["final_speed_rpm"])
        print(f"advance {advance:4.0f}°: top speed {speeds[-1]:6.0f} rpm "
              f"(RMS current {np.sqrt((result.frame[result.frame.t > 0.3][['i_a', 'i_b', 'i_c']] ** 2).to_numpy().mean()):.2f} A)",  # noqa: E501
              flush=True)
    settings = bldcsim.load_config("maxon_ec45_flat_24v", SETTINGS)
    ideal = ideal_speed_rpm(settings)
    best = int(np.argmax(speeds))
    print(f"ideal line at {RATED_TORQUE_NM * 1e3:.1f} mN·m: {ideal:.0f} rpm; the best advance "
          f"{ADVANCES_DEG[best]:.0f}° reaches {speeds[best]:.0f} rpm")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ADVANCES_DEG, speeds, "o-", label="simulated, six-step at full duty")
    ax.axhline(ideal, color="k", linestyle=":", label="datasheet's ideal line")
    ax.set_xlabel("timing advance [electrical degrees]")
    ax.set_ylabel(f"top speed at {RATED_TORQUE_NM * 1e3:.1f} mN·m [rpm]")
    ax.set_title("maxon EC 45 flat, 24 V, Hall sensors")
    ax.legend()
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/figures/timing_advance.png"))
