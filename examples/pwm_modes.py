"""PWM modes
=========

The six-step PWM's three modes through two PWM periods: what the floating phase shows.

The paper's motor at 1500 rpm under its 3 N·m, six-step at 20 kHz on Hall sensors, in each of
``high_side``, ``low_side`` and ``complementary`` (1 µs dead time); logged every 0.2 µs. Plots
the three terminal voltages over two PWM periods in the middle
of a sector, writes ``docs/figures/pwm_modes.png`` and prints, per mode, the floating phase's
terminal voltage while the chopped phase's terminal is at either rail.

    python examples/pwm_modes.py [OUT.png]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import bldcsim  # noqa: E402

MODES = ("high_side", "low_side", "complementary")
PWM_PERIOD_S = 50e-6
SETTINGS = {"control.sensorless": False, "sensors.position": "hall",
            "control.commutation": "six_step", "control.control_period": PWM_PERIOD_S,
            "inverter.dead_time": 1e-6, "simulation.initial_speed_rpm": 1500.0,
            "reference.initial_speed_rpm": 1500.0, "load.kind": "constant",
            "simulation.duration": 0.1, "simulation.log_period": 0.2e-6,
            "simulation.max_record_mb": 300.0}


def mid_sector_window(frame):
    """Two PWM periods (from a control instant) in the middle of the last whole sector."""
    sector = frame.sector.to_numpy()
    changes = np.flatnonzero(np.diff(sector)) + 1
    middle = frame.t.iloc[(changes[-2] + changes[-1]) // 2]
    start = np.floor(middle / PWM_PERIOD_S) * PWM_PERIOD_S
    return frame[(frame.t >= start) & (frame.t < start + 2 * PWM_PERIOD_S)].copy(), start


def main(out: Path) -> None:
    fig, axes = plt.subplots(len(MODES), 1, figsize=(8, 8), sharex=True)
    for ax, mode in zip(axes, MODES, strict=True):
        result = bldcsim.simulate(bldcsim.load_config("paper", SETTINGS | {
            "control.pwm.mode": mode}))
        window, start = mid_sector_window(result.frame)
        t_us = (window.t - start) * 1e6
        currents = window[["i_a", "i_b", "i_c"]].abs().mean().to_numpy()
        floating = "abc"[int(np.argmin(currents))]
        for x in "abc":
            style = {"linewidth": 2.0} if x == floating else {"linewidth": 1.0, "alpha": 0.7}
            ax.plot(t_us, window[f"v_{x}"], label=f"v_{x}" + (" (floating)" if x == floating
                                                              else ""), **style)
        ax.set_title(mode)
        ax.set_ylabel("V to the negative rail")
        ax.legend(loc="upper right", fontsize=8)
        vdc = result.settings.inverter.dc_voltage
        driven = [x for x in "abc" if x != floating]
        chopped = max(driven, key=lambda x: window[f"v_{x}"].std())
        high = window[f"v_{chopped}"].to_numpy() > 0.5 * vdc
        v_float = window[f"v_{floating}"].to_numpy()
        print(f"{mode}: chopped phase {chopped}, floating phase {floating}: "
              f"{v_float[high].mean():.1f} V while {chopped} is at the upper rail, "
              f"{v_float[~high].mean():.1f} V at the lower one "
              f"(its back-EMF {window[f'e_{floating}'].mean():.1f} V)")
    axes[-1].set_xlabel("µs from a control instant (the middle of the switches' on-time)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/figures/pwm_modes.png"))
