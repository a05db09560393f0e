"""ESC starts from every rest angle
================================

Which way a throttle-commanded ESC starts its motor, from 24 angles of the rotor at rest.

An ESC's comparator drive starts from rest without knowing where the rotor is: it drives one
pair, steps on at each timeout and commutates at once on the first crossings its polling
sees. Where the first pair pulls the rotor backwards, a rotor turning backwards shows the
polling the level a forward crossing would, and the start can lock turning the wrong way;
the firmware's stuck-rotor cut-out (``control.comparator.stuck_timeouts``) then cuts the drive.
For each preset (a throttle drive: the AM32 rigs by default, or a scenario file of one's own)
and each throttle, the throttle is switched on at 0.1 s with the rotor at rest at 24
electrical angles; prints how many starts went forward, and how many the cut-out caught, and
draws the speed of every start at the lowest throttle.

    python examples/esc_starts.py [OUT.png] [--throttle 0.05 0.1] [--preset NAME ...]
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import bldcsim  # noqa: E402

ANGLES = 24  # electrical angles at rest, over one electrical turn
ON_S = 0.1  # the throttle's step from 0
RUN_S = 3.0  # long enough for a cut-out below an input of 150 (100 timeouts of 22.5 ms)


def start(preset: str, pole_pairs: int, throttle: float, electrical_deg: float):
    """One start from rest: the result of the run."""
    mechanical_deg = electrical_deg / pole_pairs
    return bldcsim.simulate(bldcsim.load_config(preset, {
        "simulation.initial_angle_deg": mechanical_deg, "throttle.time": [ON_S],
        "throttle.value": [throttle], "simulation.duration": RUN_S,
        "simulation.log_period": 1e-3}))


def outcome(result) -> str:
    """``forward``, ``cut out`` (the drive cut itself), or the verdict's status."""
    if result.status == "ok":
        return "forward"
    if "stuck-rotor cut-out" in result.reason:
        return "cut out"
    return result.status


def main(out: Path, presets: list[str], throttles: list[float]) -> None:
    figure, axes = plt.subplots(1, len(presets), figsize=(5 * len(presets), 4), squeeze=False)
    for axis, preset in zip(axes[0], presets, strict=True):
        pole_pairs = bldcsim.load_config(preset).motor.poles // 2
        for throttle in throttles:
            counts: dict[str, int] = {}
            for k in range(ANGLES):
                result = start(preset, pole_pairs, throttle, 360.0 * k / ANGLES)
                what = outcome(result)
                counts[what] = counts.get(what, 0) + 1
                if throttle == min(throttles):
                    frame = result.frame
                    axis.plot(frame.t, frame.speed_rpm, lw=0.8,
                              color="tab:blue" if what == "forward" else "tab:red")
            summary = ", ".join(f"{n} {what}" for what, n in sorted(counts.items()))
            print(f"{preset} at throttle {throttle:g}: {summary} (of {ANGLES} rest angles)")
        axis.axhline(0.0, color="black", lw=0.5)
        axis.set(xlabel="time, s", ylabel="speed, rpm",
                 title=f"{preset}\nthrottle {min(throttles):g}: forward (blue), not (red)")
        axis.grid(True, alpha=0.3)
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110)
    print(f"figure: {out}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("out", nargs="?", type=Path,
                        default=Path("docs/figures/esc_starts.png"))
    parser.add_argument("--throttle", nargs="+", type=float, default=[0.05, 0.1])
    parser.add_argument("--preset", nargs="+",
                        default=["am32_vimdrones_nano_2216", "am32_vimdrones_1404"])
    args = parser.parse_args()
    main(args.out, args.preset, args.throttle)
