"""Inductance mismatch
===================

The sensorless drive against a wrong inductance in its model: EMF and angle errors.

The paper preset (sensorless PI) with the plant's L from −30 % to +30 % of the controller's
13 mH, with the observer's inductance identification on (the default) and off; writes
``docs/figures/inductance_mismatch.png`` and prints the figures.

    python examples/inductance_mismatch.py [OUT.png]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import bldcsim  # noqa: E402

NOMINAL_L = 0.013
RATIOS = np.round(np.arange(0.7, 1.301, 0.05), 2)


def run(ratio: float, identify: bool) -> dict[str, float]:
    result = bldcsim.simulate(bldcsim.load_config("paper", {
        "motor.inductance": NOMINAL_L * ratio, "control.motor.inductance": NOMINAL_L,
        "control.speed_controller": "pi", "observer.identify_inductance": identify,
        "protection.loss_of_sync": identify}))
    return {"final": result.metrics["final_speed_rpm"], "status": result.status,
            "emf": result.metrics["emf_rms_error_pct"], "lag": result.metrics["emf_lag_deg"],
            "sector": result.metrics["sector_mismatch_pct"]}


def main(out: Path) -> None:
    figure, (emf_axis, lag_axis) = plt.subplots(1, 2, figsize=(10, 4))
    for identify, label in ((True, "L identified (default)"), (False, "L from the model")):
        rows = [run(float(r), identify) for r in RATIOS]
        for r, row in zip(RATIOS, rows, strict=True):
            print(f"{label}: plant L {100 * (r - 1):+.0f} %: {row['status']}, "
                  f"{row['final']:.1f} rpm, EMF error {row['emf']:.2f} %, lag "
                  f"{row['lag']:.2f}°, sector mismatch {row['sector']:.2f} %")
        x = 100 * (RATIOS - 1)
        emf_axis.plot(x, [row["emf"] for row in rows], "o-", label=label)
        lag_axis.plot(x, [row["lag"] for row in rows], "o-", label=label)
    emf_axis.set(xlabel="plant L against the controller's, %", ylabel="EMF error, % of peak",
                 yscale="log", title="EMF estimate")
    lag_axis.set(xlabel="plant L against the controller's, %",
                 ylabel="mean angle error, electrical °", title="EMF angle")
    for axis in (emf_axis, lag_axis):
        axis.grid(True, alpha=0.3)
        axis.legend()
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110)
    print(f"figure: {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/figures/inductance_mismatch.png"))
