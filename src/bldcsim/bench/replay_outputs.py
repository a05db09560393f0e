"""What ``bldcsim replay`` writes: ``replay.json``, ``config.toml`` (the settings simulated,
fully resolved: the scenario with the overrides and the capture's throttle profile, re-runnable
with ``bldcsim run``), ``figures/replay.png`` and a table."""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from bldcsim.bench.capture import throttle_at  # noqa: E402
from bldcsim.bench.replay import Replay  # noqa: E402
from bldcsim.files import atomic_path, json_safe, write_text_atomic  # noqa: E402
from bldcsim.scenarios import settings_to_toml  # noqa: E402


def write_replay(replay: Replay, folder: Path) -> Path:
    """Write ``replay.json``, ``config.toml`` and ``figures/replay.png`` into ``folder``;
    return the json's path."""
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    write_text_atomic(folder / "config.toml", settings_to_toml(replay.result.settings))
    summary = {"capture": replay.capture.source, "scenario": replay.result.settings.name,
               "measured": replay.capture.measured} | replay.summary
    path = folder / "replay.json"
    write_text_atomic(path, json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
    figure = replay_figure(replay)
    with atomic_path(folder / "figures" / "replay.png") as temporary:
        figure.savefig(temporary, format="png", dpi=120)
    plt.close(figure)
    return path


def replay_figure(replay: Replay) -> plt.Figure:
    """Measured and simulated rpm and bus voltage over time, the throttle beneath."""
    capture, sim = replay.capture, replay.simulated
    figure, (speed, volts, throttle) = plt.subplots(
        3, 1, sharex=True, figsize=(10, 7), height_ratios=(3, 2, 1), layout="constrained")
    status = capture.status
    if capture.measured:
        speed.plot(status["t"], status["rpm"], lw=0.8, color="black", label="measured")
        volts.plot(status["t"], status["v_bus"], lw=0.8, color="black", label="measured")
    speed.plot(sim["t"], sim["rpm"], lw=0.8, color="tab:red", label="simulated")
    volts.plot(sim["t"], sim["v_bus"], lw=0.8, color="tab:red", label="simulated")
    speed.set_ylabel("speed [rpm]")
    volts.set_ylabel("bus voltage [V]")
    speed.legend(loc="upper left")
    speed.set_title(f"{Path(capture.source).name} replayed on {replay.result.settings.name}")
    t = sim["t"].to_numpy()
    throttle.step(t, throttle_at(capture.commands, t), where="post", lw=0.8, color="tab:blue")
    throttle.set_ylabel("throttle")
    throttle.set_xlabel("time [s]")
    for axes in (speed, volts, throttle):
        axes.grid(True, lw=0.3)
    return figure


def replay_table(summary: dict) -> str:
    """The comparison as a few lines of text."""
    def number(value, digits: int = 0) -> str:
        return "-" if value is None else f"{value:.{digits}f}"

    lines = ["steady   throttle   real rpm    sim rpm   error %"] if summary["steady"] else []
    for row in summary["steady"]:
        lines.append(f"         {row['throttle']:8.3f} {number(row['real_rpm']):>10} "
                     f"{number(row['sim_rpm']):>10} {number(row['error_pct'], 2):>9}")
    if summary["square"]:
        lines.append("square   delta  direction  real ms   sim ms")
        for row in summary["square"]:
            lines.append(f"         {row['delta']:5.3f}  {row['direction']:>9} "
                         f"{number(row['real_ms']):>8} {number(row['sim_ms']):>8}")
    peak, desyncs = summary["bus_peak_v"], summary["desyncs"]
    lines.append(f"bus peak [V]: real {number(peak['real'], 2)}, sim {number(peak['sim'], 2)}")
    lines.append(f"desyncs: real {number(desyncs['real'])}, sim "
                 f"{'not modelled' if desyncs['sim'] is None else desyncs['sim']}")
    cut_outs = summary["cut_outs"]["sim"]
    if cut_outs:
        lines.append(f"stuck-rotor cut-outs, sim: {cut_outs} (the drive stayed off until the "
                     "throttle returned to 0)")
    return "\n".join(lines)
