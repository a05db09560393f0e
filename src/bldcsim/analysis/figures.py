"""Figures of recorded runs.

Figures are plain :class:`matplotlib.figure.Figure` objects (no pyplot state, no backend
selection), so they can be built in any process and saved with :func:`save_figures`.

Long traces are thinned to about :data:`MAX_POINTS` points per line before plotting. Smooth
signals (speed, back-EMF) keep every n-th sample; fast switching signals (torque, currents,
terminal voltages) keep the minimum and the maximum of every bin of samples, so the hysteresis
ripple stays visible as a band of its true peak-to-peak width.
"""

import gc
import io
import math
import os
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import rc_context
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from bldcsim.analysis.metrics import ScenarioTiming, steady_window
from bldcsim.files import write_bytes_atomic

MAX_POINTS = 5000
"""Approximate largest number of points drawn per line."""

PNG_DPI = 110
"""Resolution of the saved PNG files, dots per inch."""

PATH_CHUNK = 1000
"""Vertices a line is drawn in at a time: a thinned trace of a long run still swings across its
axes thousands of times, and drawn in one piece the rasterizer's cells took 76 MB for Fig. 8
of a 600 s run (26 MB in pieces of 1000)."""

ZOOM_SECTORS = 1.5
"""Width of the commutation zoom, in electrical sectors (60° each)."""

PHASES = ("a", "b", "c")
"""Phase names, drawn in the colours C0, C1, C2 in every figure."""

_WIDTH_IN = 9.0
_ROW_HEIGHT_IN = 3.2


class FigureBuilders(Mapping[str, Figure]):
    """Figures by name, each built when it is read (and again at every read).

    :func:`save_figures` then holds one figure at a time: built together, the figures of a
    600 s run held 40 MB more beside its 100 MB record.

    Parameters
    ----------
    builders
        Name to a function of no arguments that builds that figure.
    """

    def __init__(self, builders: Mapping[str, Callable[[], Figure]]) -> None:
        self._builders = dict(builders)

    def __getitem__(self, name: str) -> Figure:
        return self._builders[name]()

    def __iter__(self) -> Iterator[str]:
        return iter(self._builders)

    def __len__(self) -> int:
        return len(self._builders)

    def __or__(self, other: "FigureBuilders") -> "FigureBuilders":
        return FigureBuilders({**self._builders, **other._builders})


def speed_figure(frames: Mapping[str, pd.DataFrame]) -> Figure:
    """Speed and speed reference of each case against time.

    Parameters
    ----------
    frames
        Recorded run per case, with columns ``t``, ``speed_rpm`` and ``speed_ref_rpm``.

    Returns
    -------
    Figure
        One axes; each case in its own colour, the reference dashed.
    """
    fig, (ax,) = _new_figure(1)
    for k, (case, frame) in enumerate(frames.items()):
        t = frame["t"].to_numpy(dtype=float)
        colour = f"C{k}"
        _plot(ax, t, frame["speed_rpm"], envelope=False, color=colour, label=f"{case}: speed")
        _plot(
            ax,
            t,
            frame["speed_ref_rpm"],
            envelope=False,
            color=colour,
            linestyle="--",
            linewidth=1.0,
            label=f"{case}: reference",
        )
    ax.set_title("Rotor speed")
    _finish(ax, "speed (rpm)")
    return fig


def torque_figure(frame: pd.DataFrame) -> Figure:
    """True, estimated and reference electromagnetic torque and the load torque against time.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``torque``, ``torque_est``, ``torque_ref`` and
        ``load_torque``.

    Returns
    -------
    Figure
        One axes; torque traces drawn as min/max envelopes.
    """
    fig, (ax,) = _new_figure(1)
    t = frame["t"].to_numpy(dtype=float)
    traces = (
        ("torque", r"$T_e$ (true)", {"color": "C0", "linewidth": 0.6}),
        ("torque_est", r"$\hat{T}_e$ (estimate)", {"color": "C1", "linewidth": 0.6, "alpha": 0.7}),
        ("torque_ref", r"$T^*$ (reference)", {"color": "k", "linewidth": 1.0}),
        ("load_torque", r"$T_L$ (load)", {"color": "C3", "linewidth": 1.2, "linestyle": "--"}),
    )
    for column, label, style in traces:
        _plot(ax, t, frame[column], envelope=True, label=label, **style)
    ax.set_title("Electromagnetic and load torque")
    _finish(ax, "torque (N·m)")
    return fig


def currents_figure(frame: pd.DataFrame) -> Figure:
    """Phase currents against time.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``i_a``, ``i_b`` and ``i_c``.

    Returns
    -------
    Figure
        One axes; currents drawn as min/max envelopes.
    """
    fig, (ax,) = _new_figure(1)
    t = frame["t"].to_numpy(dtype=float)
    for k, phase in enumerate(PHASES):
        _plot(
            ax,
            t,
            frame[f"i_{phase}"],
            envelope=True,
            color=f"C{k}",
            linewidth=0.6,
            label=f"$i_{phase}$",
        )
    ax.set_title("Phase currents")
    _finish(ax, "current (A)")
    return fig


def backemf_figure(frame: pd.DataFrame) -> Figure:
    """Phase back-EMFs and the stationary-frame back-EMF against time.

    The stationary components are labelled with the paper's names as well: the paper's
    "dq" frame is the stationary frame with ``e_q = e_α`` and ``e_d = −e_β``.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``e_a``, ``e_b``, ``e_c``, ``e_alpha`` and ``e_beta``.

    Returns
    -------
    Figure
        Two axes sharing time: phase EMFs above, α/β components below.
    """
    fig, (ax_phase, ax_ab) = _new_figure(2)
    t = frame["t"].to_numpy(dtype=float)
    for k, phase in enumerate(PHASES):
        _plot(ax_phase, t, frame[f"e_{phase}"], envelope=False, color=f"C{k}", label=f"$e_{phase}$")
    _plot(ax_ab, t, frame["e_alpha"], envelope=False, color="C4", label=r"$e_\alpha$ (= $e_q$)")
    _plot(ax_ab, t, frame["e_beta"], envelope=False, color="C5", label=r"$e_\beta$ (= $-e_d$)")
    ax_phase.set_title("Back-EMF")
    _finish(ax_phase, "phase back-EMF (V)")
    _finish(ax_ab, "stationary back-EMF (V)")
    return fig


def commutation_figure(frame: pd.DataFrame, timing: ScenarioTiming) -> Figure:
    """Terminal voltages and phase currents zoomed on one commutation in the steady state.

    The zoom spans :data:`ZOOM_SECTORS` electrical sectors centred on the first sector change in
    the steady window (see :func:`~bldcsim.analysis.metrics.steady_window`); the sector width is
    taken from the mean electrical speed there. The phase that floats (carries the least current)
    on each side of the change is named on the voltage axes, where its terminal voltage follows
    its back-EMF. Without a sector change in the steady window the whole window is shown.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``theta_e``, ``sector``, ``v_a``, ``v_b``, ``v_c``,
        ``i_a``, ``i_b`` and ``i_c``.
    timing
        Scenario timing, which sets the steady window.

    Returns
    -------
    Figure
        Two axes sharing time (ms from the sector change): voltages above, currents below.
    """
    t = frame["t"].to_numpy(dtype=float)
    sector = frame["sector"].to_numpy()
    start = steady_window(frame, timing)[0]
    steady = t >= start
    half = 0.5 * ZOOM_SECTORS * _sector_duration(t[steady], frame["theta_e"].to_numpy()[steady])
    change = _first_sector_change(t, sector, start, half)
    fig, (ax_v, ax_i) = _new_figure(2)
    if change is None:
        shown, origin = steady, start
        ax_v.set_title("No sector change in the steady window: whole window shown")
    else:
        origin = float(t[change])
        shown = (t >= origin - half) & (t <= origin + half)
        ax_v.set_title(
            f"Commutation, sector {sector[change - 1]} → {sector[change]} at t = {origin:.4f} s"
        )
    ms = 1e3 * (t[shown] - origin)
    currents = np.stack([frame[f"i_{phase}"].to_numpy(dtype=float)[shown] for phase in PHASES])
    voltages = np.stack([frame[f"v_{phase}"].to_numpy(dtype=float)[shown] for phase in PHASES])
    for k, phase in enumerate(PHASES):
        style = {"color": f"C{k}", "linewidth": 0.8}
        _plot(ax_v, ms, voltages[k], envelope=True, label=f"$v_{phase}$", **style)
        _plot(ax_i, ms, currents[k], envelope=True, label=f"$i_{phase}$", **style)
    if change is not None:
        _mark_commutation(ax_v, ax_i, ms, currents)
    _finish(ax_v, "terminal voltage to DC− (V)")
    _finish(ax_i, "current (A)")
    ax_i.set_xlabel("time from sector change (ms)" if change is not None else "time (ms)")
    return fig


def save_figures(figs: Mapping[str, Figure], folder: str | os.PathLike[str]) -> list[Path]:
    """Save figures as PNG files, each written atomically.

    Parameters
    ----------
    figs
        Figures by name; each is written to ``<folder>/<name>.png``.
    folder
        Destination folder, created if needed.

    Returns
    -------
    list of Path
        The written files, in the order of ``figs``.

    Raises
    ------
    ValueError
        If a name is empty or is not a plain file name.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in figs:
        if not name or Path(name).name != name:
            raise ValueError(f"figure name {name!r} is not a plain file name")
    for name, fig in figs.items():
        buffer = io.BytesIO()
        with rc_context({"agg.path.chunksize": PATH_CHUNK}):
            fig.savefig(buffer, format="png", dpi=PNG_DPI)
        path = folder / f"{name}.png"
        write_bytes_atomic(path, buffer.getvalue())
        paths.append(path)
        del fig
        gc.collect()  # a figure is a web of reference cycles: free it (and its canvas) now
    return paths


def _new_figure(rows: int) -> tuple[Figure, list[Axes]]:
    """A figure with ``rows`` stacked axes sharing the time axis."""
    fig = Figure(figsize=(_WIDTH_IN, 1.2 + _ROW_HEIGHT_IN * rows), layout="constrained")
    axes = list(fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0])
    axes[-1].set_xlabel("time (s)")
    return fig, axes


def _finish(ax: Axes, ylabel: str) -> None:
    """Label the y axis, add a grid and a legend of the labelled lines."""
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")


def _plot(ax: Axes, t: NDArray[np.float64], values: Any, *, envelope: bool, **style: Any) -> None:
    """Plot one trace, thinned to about :data:`MAX_POINTS` points.

    ``envelope`` keeps the minimum and maximum of every bin (for fast signals); otherwise every
    n-th sample is kept.
    """
    y = np.asarray(values, dtype=float)
    keep = _envelope_indices(y, MAX_POINTS) if envelope else _stride_indices(y.size, MAX_POINTS)
    ax.plot(t[keep], y[keep], **style)


def _stride_indices(n: int, max_points: int) -> NDArray[np.intp]:
    """Indices of every k-th of ``n`` samples (and the last), at most about ``max_points``."""
    if n <= max_points:
        return np.arange(n)
    step = math.ceil(n / max_points)
    return np.unique(np.append(np.arange(0, n, step), n - 1))


def _envelope_indices(y: NDArray[np.float64], max_points: int) -> NDArray[np.intp]:
    """Indices of the minimum and maximum of each bin of samples, in time order.

    Bins are as wide as needed for about ``max_points`` indices; the few samples after the last
    full bin are all kept.
    """
    n = y.size
    if n <= max_points:
        return np.arange(n)
    width = math.ceil(2 * n / max_points)
    bins = n // width
    body = y[: bins * width].reshape(bins, width)
    starts = np.arange(bins) * width
    extremes = (starts + np.argmin(body, axis=1), starts + np.argmax(body, axis=1))
    return np.unique(np.concatenate((*extremes, np.arange(bins * width, n))))


def _sector_duration(t: NDArray[np.float64], theta_e: NDArray[np.float64]) -> float:
    """Duration of one 60° electrical sector at the mean electrical speed, s (inf at rest)."""
    if t.size < 2:
        return math.inf
    angle = np.unwrap(theta_e.astype(float))
    travel = abs(float(angle[-1] - angle[0]))
    if travel == 0.0:
        return math.inf
    return (math.pi / 3.0) * float(t[-1] - t[0]) / travel


def _first_sector_change(
    t: NDArray[np.float64], sector: NDArray[Any], start: float, half: float
) -> int | None:
    """Index of the first sector change at or after ``start`` with ±``half`` inside the run."""
    changes = np.flatnonzero(np.diff(sector) != 0) + 1
    at = t[changes]
    fits = changes[(at >= start) & (at - half >= t[0]) & (at + half <= t[-1])]
    return int(fits[0]) if fits.size else None


def _mark_commutation(
    ax_v: Axes, ax_i: Axes, ms: NDArray[np.float64], currents: NDArray[np.float64]
) -> None:
    """Mark the sector change and name the floating phase on each side of it."""
    for ax in (ax_v, ax_i):
        ax.axvline(0.0, color="0.4", linestyle=":", linewidth=1.0)
    for side in (ms < 0.0, ms >= 0.0):
        if not side.any():
            continue
        rms = np.sqrt(np.mean(currents[:, side] ** 2, axis=1))
        ax_v.text(
            float(np.mean(ms[side])),
            0.97,
            f"phase {PHASES[int(np.argmin(rms))]} floating",
            transform=ax_v.get_xaxis_transform(),
            ha="center",
            va="top",
            fontsize="small",
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
        )
