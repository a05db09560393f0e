"""Reproductions of the paper's Figs 8–12 and zoom figures of a recorded sensorless run.

Every function takes recorded frames (columns of :data:`bldcsim.signals.COLUMNS`) and returns a
plain :class:`matplotlib.figure.Figure`, drawn with the helpers of
:mod:`bldcsim.analysis.figures` (thinning of long traces, labels, legends) and saved with
:func:`~bldcsim.analysis.figures.save_figures`; :func:`paper_figures` builds them all.

The paper's "dq" frame is the stationary frame: ``e_q = e_α`` and ``e_d = −e_β`` (Theory, "Units and
conventions"). Event times are read from the frame, never assumed: the load step is the first sample
whose load torque differs from the first one (:func:`load_step_time`), the hand-over from the
start-up to the observer the first sample in the running mode (:func:`handover_time`). Steady-state
windows and the overshoot and dip quoted in legends are those of :mod:`bldcsim.analysis.metrics`, so
the figures show what the report's numbers measure.

Colours: the true (real) value is C0, the estimate C1, the MMRAS reference model C2, the speed
or torque reference black.
"""

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from bldcsim.analysis.figures import (
    _ROW_HEIGHT_IN,
    _WIDTH_IN,
    FigureBuilders,
    _finish,
    _new_figure,
    _plot,
    _sector_duration,
)
from bldcsim.analysis.metrics import (
    ScenarioTiming,
    _dip_pct,
    _load_deviation,
    _overshoot_pct,
    _step_response,
    steady_window,
)
from bldcsim.analysis.observer_metrics import _startup_time
from bldcsim.control.supervisor import (
    ALIGN_FIRST,
    ALIGN_SECOND,
    COASTING,
    DETECTING,
    GO,
    OWN_START,
    RUNNING,
    TRIPPED,
    WAITING,
)

FloatArray = NDArray[np.float64]

PI_CASE = "pi"
"""Case name of the PI speed controller, shown in Fig. 12 (a)–(b)."""
MMRAS_CASE = "mmras"
"""Case name of the MMRAS speed controller, shown in Fig. 12 (c)–(d)."""

EMF_ZOOM_PERIODS = 3.0
"""Width of the back-EMF zoom of Figs 8–9 (c), in electrical periods."""
PERIOD_LOOKBACK_S = 0.02
"""The electrical period is measured over this long before the end of the EMF zoom, s."""
TORQUE_ZOOM_S = 0.02
"""Width of the steady-state torque zoom of Fig. 11 (b), s."""
LOAD_ZOOM_S = (-0.02, 0.15)
"""Span of :func:`zoom_load_step` around the load step, s."""
STARTUP_TAIL_S = 0.05
""":func:`zoom_startup` ends this long after the hand-over, s."""
INSET_BAND = 0.05
"""Half-height of the Fig. 12 insets around the final reference, as a fraction of it."""
MODE_ROW_RATIO = 0.45
"""Height of the mode axes of :func:`zoom_startup` relative to the other two."""

MODE_NAMES = {ALIGN_FIRST: "align 1", ALIGN_SECOND: "align 2", GO: "go", RUNNING: "running"}
"""Name of each start-up mode (column ``mode``)."""
OCCASIONAL_MODE_NAMES = {WAITING: "waiting", TRIPPED: "tripped", COASTING: "coasting",
                         DETECTING: "detect", OWN_START: "own start"}
"""Name of each mode not every start-up goes through, named on the mode axis only where it
occurs: the legs off, or the initial position detection."""
_MODE_COLOURS = {
    ALIGN_FIRST: "tab:purple",
    ALIGN_SECOND: "tab:pink",
    GO: "tab:orange",
    RUNNING: "tab:green",
    WAITING: "tab:gray",
    TRIPPED: "tab:red",
    COASTING: "tab:brown",
    DETECTING: "tab:blue",
    OWN_START: "tab:olive",
}

_REAL = {"color": "C0", "linewidth": 0.9}
_ESTIMATE = {"color": "C1", "linewidth": 0.9}
_REFERENCE = {"color": "k", "linestyle": "--", "linewidth": 1.0}
_MODEL = {"color": "C2", "linestyle": "-.", "linewidth": 1.2}
_SPEED_PANELS = {
    PI_CASE: (("a", "real", "speed_rpm", _REAL), ("b", "estimated", "speed_est_rpm", _ESTIMATE)),
    MMRAS_CASE: (("c", "real", "speed_rpm", _REAL), ("d", "estimated", "speed_est_rpm", _ESTIMATE)),
}
_EVENT = {"color": "0.35", "linestyle": ":", "linewidth": 1.0}
_WINDOW = {"color": "0.5", "alpha": 0.15, "linewidth": 0}
_TIME_LABEL = "time (s)"


def load_step_time(frame: pd.DataFrame) -> float | None:
    """Time of the load step: the first sample whose ``load_torque`` differs from the first.

    Parameters
    ----------
    frame
        Recorded run with columns ``t`` and ``load_torque``.

    Returns
    -------
    float or None
        Time in s, or ``None`` if the load never changes.
    """
    return _first_change(_time(frame), frame["load_torque"].to_numpy(dtype=float))


def handover_time(frame: pd.DataFrame) -> float | None:
    """Time of the hand-over from the start-up to the observer: the first running sample.

    Parameters
    ----------
    frame
        Recorded run with columns ``t`` and ``mode``.

    Returns
    -------
    float or None
        Time in s (the first sample for a run without start-up), or ``None`` if the drive never
        runs.
    """
    time = _startup_time(_time(frame), frame["mode"].to_numpy())
    return None if math.isnan(time) else time


def fig08_emf_q(frame: pd.DataFrame) -> Figure:
    """Paper Fig. 8: back-EMF ``e_q`` (= ``e_α``), (a) real, (b) estimated, (c) both zoomed.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``theta_e``, ``mode``, ``load_torque``, ``e_alpha`` and
        ``e_alpha_est``.

    Returns
    -------
    Figure
        (a) and (b) over the whole run sharing time, (c) overlaying both over
        :data:`EMF_ZOOM_PERIODS` electrical periods ending at the load step (at the end of the
        run without one).
    """
    real = frame["e_alpha"].to_numpy(dtype=float)
    estimate = frame["e_alpha_est"].to_numpy(dtype=float)
    return _emf_figure(frame, real, estimate, r"$e_q$ (= $e_\alpha$)", "Fig. 8: Back-EMF")


def fig09_emf_d(frame: pd.DataFrame) -> Figure:
    """Paper Fig. 9: back-EMF ``e_d`` (= ``−e_β``), (a) real, (b) estimated, (c) both zoomed.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``theta_e``, ``mode``, ``load_torque``, ``e_beta`` and
        ``e_beta_est``.

    Returns
    -------
    Figure
        Laid out as :func:`fig08_emf_q`.
    """
    real = -frame["e_beta"].to_numpy(dtype=float)
    estimate = -frame["e_beta_est"].to_numpy(dtype=float)
    return _emf_figure(frame, real, estimate, r"$e_d$ (= $-e_\beta$)", "Fig. 9: Back-EMF")


def fig10_parameters(frame: pd.DataFrame, inertia: float, damping: float) -> Figure:
    """Paper Fig. 10: parameters identified by RLS, (a) damping ``B̂``, (b) inertia ``Ĵ``.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``mode``, ``load_torque``, ``damping_est`` and
        ``inertia_est``.
    inertia, damping
        The plant's true J (kg·m²) and B (N·m·s/rad), drawn dashed.

    Returns
    -------
    Figure
        Two axes sharing time, each from 0 to twice the truth (when it is positive), so the
        nominal values held before the RLS runs do not squash the view; the legend gives the
        final error.
    """
    fig, axes = _new_figure(2)
    t = _time(frame)
    panels = (
        ("damping_est", damping, r"$\hat{B}$", "B", "N·m·s/rad", "(a) Viscous damping coefficient"),
        ("inertia_est", inertia, r"$\hat{J}$", "J", "kg·m²", "(b) Moment of inertia"),
    )
    for ax, (column, truth, symbol, name, unit, title) in zip(axes, panels, strict=True):
        estimate = frame[column].to_numpy(dtype=float)
        _plot(ax, t, estimate, envelope=False, label=_final_error_label(symbol, estimate, truth),
              zorder=3, **_ESTIMATE)
        ax.axhline(truth, label=f"true {name} = {truth:g} {unit}", **_REFERENCE)
        if truth > 0.0:
            ax.set_ylim(0.0, 2.0 * truth)
        _mark_events(ax, frame, text=ax is axes[0])
        ax.set_title(title)
        _finish(ax, f"{symbol} ({unit})")
    fig.suptitle("Fig. 10: Shaft parameters identified by RLS")
    _label_time(axes)
    return fig


def fig11_torque(frame: pd.DataFrame) -> Figure:
    """Paper Fig. 11: (a) estimated load torque, (b) estimated torque in the steady state.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``speed_rpm``, ``speed_ref_rpm``, ``mode``,
        ``load_torque``, ``load_torque_est``, ``torque``, ``torque_est`` and ``torque_ref``.

    Returns
    -------
    Figure
        (a) ``T̂_L`` and ``T_L`` over the whole run; (b) ``T̂_e``, ``T_e`` and ``T*`` over the
        first :data:`TORQUE_ZOOM_S` of the steady window of
        :func:`~bldcsim.analysis.metrics.steady_window` (after the load step has settled), with
        the ripple and the mean error of ``T̂_e`` in the title.
    """
    fig, (ax_load,), ax_zoom = _stack_and_zoom(1)
    t = _time(frame)
    _plot(ax_load, t, frame["load_torque"], envelope=False, label=r"$T_L$ (real)", **_REAL)
    _plot(ax_load, t, frame["load_torque_est"], envelope=True, label=r"$\hat{T}_L$ (estimated)",
          **_ESTIMATE)
    start = steady_window(frame, _timing(frame))[0]
    shown = (t >= start) & (t <= start + TORQUE_ZOOM_S)
    ax_load.axvspan(start, start + TORQUE_ZOOM_S, label="window of (b)", **_WINDOW)
    _mark_events(ax_load, frame, text=True)
    ax_load.set_title("(a) Estimated load torque")
    torque = frame["torque"].to_numpy(dtype=float)[shown]
    estimate = frame["torque_est"].to_numpy(dtype=float)[shown]
    _plot(ax_zoom, t[shown], torque, envelope=True, label=r"$T_e$ (real)", color="C0",
          linewidth=2.0)
    _plot(ax_zoom, t[shown], estimate, envelope=True, label=r"$\hat{T}_e$ (estimated)",
          **_ESTIMATE)
    _plot(ax_zoom, t[shown], frame["torque_ref"].to_numpy()[shown], envelope=False,
          label=r"$T^*$ (reference)", color="k", linewidth=1.2)
    ax_zoom.set_title(
        "(b) Estimated electromagnetic torque in steady state: "
        f"ripple {_peak_to_peak(estimate):.2f} N·m p-p, "
        f"mean error {_mean(estimate - torque):.2g} N·m"
    )
    _finish(ax_load, "load torque (N·m)")
    _finish(ax_zoom, "torque (N·m)")
    fig.suptitle("Fig. 11: Load and electromagnetic torque")
    _label_time([ax_load, ax_zoom])
    return fig


def fig12_speed(frames: Mapping[str, pd.DataFrame], pi_label: str) -> Figure:
    """Paper Fig. 12: rotor speed, real and estimated, with the PI and with the MMRAS controller.

    Parameters
    ----------
    frames
        Recorded runs by case; the cases :data:`PI_CASE` and :data:`MMRAS_CASE` are shown, in
        that order, each one present giving two panels. Columns ``t``, ``speed_rpm``,
        ``speed_est_rpm``, ``speed_ref_rpm``, ``mode``, ``load_torque`` and, for the MMRAS,
        ``speed_model_rpm``.
    pi_label
        Name of the PI variant shown, e.g. ``"PI (anti-windup on)"``, used in titles.

    Returns
    -------
    Figure
        Panels (a) real and (b) estimated speed with the PI, (c) real and (d) estimated speed
        with the MMRAS (the paper's letters even when one case is missing), sharing time and the
        speed range, each with the reference (and the MMRAS reference model), the overshoot in
        the legend and an inset around the final reference.

    Raises
    ------
    ValueError
        If neither case is in ``frames``.
    """
    shown = _speed_cases(frames)
    fig, axes = _new_figure(2 * len(shown))
    for k, case in enumerate(shown):
        label = _case_label(case, pi_label)
        panels = zip(axes[2 * k : 2 * k + 2], _SPEED_PANELS[case], strict=True)
        for ax, (letter, which, column, style) in panels:
            _speed_panel(ax, frames[case], case, which, column, style)
            ax.set_title(f"({letter}) {which.capitalize()} speed with {label}")
            _mark_events(ax, frames[case], text=ax is axes[0])
    _share_ylim(axes)
    names = " and with ".join(_case_label(case, pi_label) for case in shown)
    fig.suptitle(f"Fig. 12: Rotor speed with {names}")
    _label_time(axes)
    return fig


def zoom_load_step(frames: Mapping[str, pd.DataFrame], *, pi_label: str = "PI") -> Figure:
    """Speed and load-torque estimate of each case around the load step.

    Parameters
    ----------
    frames
        Recorded runs by case, with columns ``t``, ``speed_rpm``, ``speed_est_rpm``,
        ``speed_ref_rpm``, ``load_torque`` and ``load_torque_est``; runs without a load step
        are left out.
    pi_label
        Name of the PI variant, used for the case :data:`PI_CASE` in the legends.

    Returns
    -------
    Figure
        Two axes over :data:`LOAD_ZOOM_S` around each run's load step, in ms from it: real
        (solid) and estimated (dashed) speed of each case with the dip in the legend, and the
        estimated load torque of each case against the true load.
    """
    fig, (ax_speed, ax_load) = _new_figure(2)
    stepped = {case: frame for case, frame in frames.items() if load_step_time(frame) is not None}
    for k, (case, frame) in enumerate(stepped.items()):
        _load_step_traces(ax_speed, ax_load, frame, _case_label(case, pi_label), f"C{k}")
    if stepped:
        ms, window = _load_window(next(iter(stepped.values())))
        ax_speed.plot(ms, window["speed_ref_rpm"], label="reference", **_REFERENCE)
        ax_load.plot(ms, window["load_torque"], label=r"$T_L$ (real)", **_REFERENCE)
        ax_speed.set_title(f"Speed at the load step, {_load_step_text(window)}")
    else:
        ax_speed.set_title("No load step in the recorded runs")
    for ax in (ax_speed, ax_load):
        ax.axvline(0.0, **_EVENT)
    ax_load.set_title(r"Estimated load torque $\hat{T}_L$ at the load step")
    _finish(ax_speed, "speed (rpm)")
    _finish(ax_load, "load torque (N·m)")
    _label_time([ax_speed, ax_load], "time from the load step (ms)")
    return fig


def zoom_startup(frame: pd.DataFrame) -> Figure:
    """Speed, torque and start-up mode from standstill to just after the hand-over.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``mode``, ``speed_rpm``, ``speed_est_rpm``,
        ``torque``, ``torque_est`` and ``torque_ref``.

    Returns
    -------
    Figure
        Three axes sharing time, from the first sample to :data:`STARTUP_TAIL_S` after the
        hand-over (the whole run if the drive never runs), the start-up phases shaded in
        every axes and named on the mode axis.
    """
    fig, (ax_speed, ax_torque, ax_mode) = _new_figure(3)
    ax_mode.get_subplotspec().get_gridspec().set_height_ratios((1.0, 1.0, MODE_ROW_RATIO))
    fig.set_size_inches(_WIDTH_IN, 1.2 + _ROW_HEIGHT_IN * (2.0 + MODE_ROW_RATIO))
    t = _time(frame)
    handover = handover_time(frame)
    stop = t[-1] if handover is None else min(t[-1], handover + STARTUP_TAIL_S)
    shown = t <= stop
    part = frame[shown]
    ts = t[shown]
    _plot(ax_speed, ts, part["speed_rpm"], envelope=False, label="real", **_REAL)
    _plot(ax_speed, ts, part["speed_est_rpm"], envelope=False, label="estimated", **_ESTIMATE)
    _plot(ax_torque, ts, part["torque"], envelope=True, label=r"$T_e$ (real)", **_REAL)
    _plot(ax_torque, ts, part["torque_est"], envelope=True, label=r"$\hat{T}_e$ (estimated)",
          color="C1", linewidth=0.9, alpha=0.8)
    _plot(ax_torque, ts, part["torque_ref"], envelope=False, label=r"$T^*$ (reference)",
          color="k", linewidth=1.0)
    _mode_axes(ax_mode, ts, part["mode"].to_numpy())
    for ax in (ax_speed, ax_torque, ax_mode):
        _shade_modes(ax, ts, part["mode"].to_numpy())
    handed = "no hand-over" if handover is None else f"hand-over at t = {handover:.4f} s"
    modes = set(part["mode"].to_numpy().tolist())
    found = ("initial position detection" if DETECTING in modes and ALIGN_FIRST not in modes
             else "alignment")
    ax_speed.set_title(f"Sensorless start-up: {found}, go, {handed}")
    ax_torque.set_title("Electromagnetic torque")
    ax_mode.set_title("Start-up mode")
    _finish(ax_speed, "speed (rpm)")
    _finish(ax_torque, "torque (N·m)")
    _finish(ax_mode, "mode")
    ax_speed.set_xlim(ts[0], ts[-1])
    _label_time([ax_speed, ax_torque, ax_mode])
    return fig


def observer_error(frame: pd.DataFrame) -> Figure:
    """Errors of the sensorless estimates while the observer runs.

    Parameters
    ----------
    frame
        Recorded run with columns ``t``, ``mode``, ``speed_ref_rpm``, ``speed_rpm``,
        ``speed_est_rpm``, ``load_torque``, ``e_alpha``, ``e_beta``, ``e_alpha_est``,
        ``e_beta_est``, ``theta_e`` and ``theta_e_est``.

    Returns
    -------
    Figure
        Three axes sharing time over the running samples: ``|ê_αβ − e_αβ|`` (V), the angle
        error ``wrap(θ̂_e − θ_e)`` (electrical degrees) and the speed-estimate error (rpm), the
        RMS over the steady window of :func:`~bldcsim.analysis.metrics.steady_window` in each
        legend.
    """
    fig, axes = _new_figure(3)
    running = frame["mode"].to_numpy() == RUNNING
    if not running.any():
        axes[0].set_title("The observer never runs")
        return fig

    def column(name: str) -> FloatArray:  # the running samples of one column
        return frame[name].to_numpy(dtype=float)[running]

    t = column("t")
    start = steady_window(frame, _timing(frame))[0]
    steady = t >= start
    emf = np.hypot(column("e_alpha_est") - column("e_alpha"),
                   column("e_beta_est") - column("e_beta"))
    peak = _max(np.hypot(column("e_alpha")[steady], column("e_beta")[steady]))
    angle = np.degrees(_wrap(column("theta_e_est") - column("theta_e")))
    speed = column("speed_est_rpm") - column("speed_rpm")
    panels = (
        (emf, r"$|\hat{e}_{\alpha\beta} - e_{\alpha\beta}|$", "V", "Back-EMF estimation error"),
        (angle, r"$\hat{\theta}_e - \theta_e$", "° electrical", "Rotor angle error"),
        (speed, r"$\hat{\omega} - \omega$", "rpm", "Speed estimation error"),
    )
    for ax, (values, symbol, unit, title) in zip(axes, panels, strict=True):
        rms = _rms(values[steady])
        label = f"{symbol}: steady-state RMS {rms:.3g} {unit}"
        if values is emf:
            label += rf" ({100.0 * rms / peak:.2g} % of peak $|e_{{\alpha\beta}}|$)"
        _plot(ax, t, values, envelope=True, label=label, color="C3", linewidth=0.7)
        ax.axhline(0.0, color="k", linewidth=0.6)
        ax.axvspan(start, t[-1], label="steady window", **_WINDOW)
        _mark_events(ax, frame, text=ax is axes[0])
        ax.set_title(title)
        _finish(ax, f"{symbol} ({unit})")
    axes[0].set_xlim(t[0], t[-1])
    fig.suptitle("Observer errors while running (after the hand-over)")
    _label_time(axes)
    return fig


def paper_figures(
    frames: Mapping[str, pd.DataFrame], *, inertia: float, damping: float, pi_label: str
) -> FigureBuilders:
    """All figures of this module, keyed by the file stem to save them under, each built when
    it is read.

    Parameters
    ----------
    frames
        Recorded runs by case. The single-run figures use the case :data:`MMRAS_CASE` if present,
        else the first case; Fig. 12 needs :data:`PI_CASE` or :data:`MMRAS_CASE`.
    inertia, damping
        The plant's true J (kg·m²) and B (N·m·s/rad), for Fig. 10.
    pi_label
        Name of the PI variant, e.g. ``"PI (anti-windup on)"``.

    Returns
    -------
    FigureBuilders
        In this order: ``fig08_emf_q``, ``fig09_emf_d``, ``fig10_parameters``,
        ``fig11_torque``, ``fig12_speed``, ``zoom_load_step``, ``zoom_startup`` and
        ``observer_error``.

    Raises
    ------
    ValueError
        If ``frames`` is empty or holds neither Fig. 12 case.
    """
    if not frames:
        raise ValueError("paper_figures needs at least one recorded run")
    main = frames[MMRAS_CASE] if MMRAS_CASE in frames else next(iter(frames.values()))
    _speed_cases(frames)  # now: the figures are built later, when they are saved
    return FigureBuilders({
        "fig08_emf_q": lambda: fig08_emf_q(main),
        "fig09_emf_d": lambda: fig09_emf_d(main),
        "fig10_parameters": lambda: fig10_parameters(main, inertia, damping),
        "fig11_torque": lambda: fig11_torque(main),
        "fig12_speed": lambda: fig12_speed(frames, pi_label),
        "zoom_load_step": lambda: zoom_load_step(frames, pi_label=pi_label),
        "zoom_startup": lambda: zoom_startup(main),
        "observer_error": lambda: observer_error(main),
    })


def _speed_cases(frames: Mapping[str, pd.DataFrame]) -> list[str]:
    """The cases Fig. 12 shows, :data:`PI_CASE` and :data:`MMRAS_CASE` where present.

    Raises
    ------
    ValueError
        If neither is in ``frames``.
    """
    shown = [case for case in (PI_CASE, MMRAS_CASE) if case in frames]
    if not shown:
        raise ValueError(f"fig12_speed needs the case {PI_CASE!r} or {MMRAS_CASE!r}")
    return shown


def _emf_figure(
    frame: pd.DataFrame, real: FloatArray, estimate: FloatArray, symbol: str, title: str
) -> Figure:
    """Figs 8–9: real and estimated EMF over the run, and both over a steady zoom."""
    fig, (ax_real, ax_est), ax_zoom = _stack_and_zoom(2)
    t = _time(frame)
    start, stop = _emf_zoom_window(frame)
    shown = (t >= start) & (t <= stop)
    _plot(ax_real, t, real, envelope=False, label="real", **_REAL)
    _plot(ax_est, t, estimate, envelope=True, label="estimated (observer)", **_ESTIMATE)
    _plot(ax_zoom, t[shown], real[shown], envelope=False, label="real", linewidth=1.6,
          color="C0")
    error = _rms(estimate[shown] - real[shown])
    _plot(ax_zoom, t[shown], estimate[shown], envelope=True,
          label=f"estimated (RMS error {error:.2g} V)", **_ESTIMATE)
    for ax in (ax_real, ax_est):
        ax.axvspan(start, stop, label="window of (c)", **_WINDOW)
        _mark_events(ax, frame, text=ax is ax_real)
    ax_real.set_title("(a) Real value")
    ax_est.set_title("(b) Estimated value")
    ax_zoom.set_title(f"(c) Real and estimated, {EMF_ZOOM_PERIODS:g} electrical periods "
                      f"before the {'end' if load_step_time(frame) is None else 'load step'}")
    for ax in (ax_real, ax_est, ax_zoom):
        _finish(ax, f"{symbol} (V)")
    fig.suptitle(f"{title} {symbol} in the stationary frame")
    _label_time([ax_real, ax_est, ax_zoom])
    return fig


def _emf_zoom_window(frame: pd.DataFrame) -> tuple[float, float]:
    """Start and end of the EMF zoom, s: whole electrical periods up to the load step.

    Ends at the load step (at the last sample without one) and starts no earlier than the
    hand-over.
    """
    t = _time(frame)
    step = load_step_time(frame)
    stop = float(t[-1]) if step is None else step
    before = (t >= stop - PERIOD_LOOKBACK_S) & (t < stop)
    period = 6.0 * _sector_duration(t[before], frame["theta_e"].to_numpy()[before])
    handover = handover_time(frame)
    earliest = float(t[0]) if handover is None else handover
    return max(earliest, stop - EMF_ZOOM_PERIODS * period), stop


def _speed_panel(ax: Axes, frame: pd.DataFrame, case: str, which: str, column: str,
                 style: Mapping[str, Any]) -> None:
    """One Fig. 12 panel: a speed, its reference and, for the MMRAS, the reference model.

    The legend gives the overshoot; an inset shows the same lines within :data:`INSET_BAND` of
    the final reference.
    """
    t = _time(frame)
    traces = [
        (column, f"{which} speed (overshoot {_overshoot(frame, column):.2f} %)", style),
        ("speed_ref_rpm", "reference", _REFERENCE),
    ]
    if case == MMRAS_CASE:
        traces.append(("speed_model_rpm", "MMRAS reference model", _MODEL))
    for name, label, trace_style in traces:
        _plot(ax, t, frame[name], envelope=False, label=label, **trace_style)
    _finish(ax, "speed (rpm)")
    ax.legend(loc="center left", fontsize="small")
    inset = _speed_inset(ax, frame)
    if inset is not None:
        for name, _, trace_style in traces:
            _plot(inset, t, frame[name], envelope=False, **trace_style)


def _speed_inset(ax: Axes, frame: pd.DataFrame) -> Axes | None:
    """Empty inset axes within :data:`INSET_BAND` of the final reference, or ``None``.

    It spans from the hand-over (the first sample without one) to the end, in the units of its
    parent; there is none for a zero final reference.
    """
    t = _time(frame)
    ref = float(frame["speed_ref_rpm"].iloc[-1])
    if ref == 0.0:
        return None
    handover = handover_time(frame)
    inset = ax.inset_axes((0.5, 0.08, 0.47, 0.52))
    inset.set_xlim(t[0] if handover is None else handover, t[-1])
    inset.set_ylim(*sorted((ref * (1.0 - INSET_BAND), ref * (1.0 + INSET_BAND))))
    inset.grid(True, alpha=0.3)
    inset.tick_params(labelsize="x-small")
    inset.set_title(f"zoom: reference ± {100 * INSET_BAND:g} % (rpm against s)",
                    fontsize="x-small")
    return inset


def _load_step_traces(ax_speed: Axes, ax_load: Axes, frame: pd.DataFrame, label: str,
                      colour: str) -> None:
    """One case of :func:`zoom_load_step`: speeds and load-torque estimate around the step."""
    ms, window = _load_window(frame)
    t = _time(frame)
    dip = _dip_pct(_load_deviation(t, frame["speed_rpm"].to_numpy(dtype=float),
                                   _timing(frame))[1])
    ax_speed.plot(ms, window["speed_rpm"], color=colour, linewidth=1.4,
                  label=f"{label}: real (dip {dip:.2f} %)")
    ax_speed.plot(ms, window["speed_est_rpm"], color=colour, linestyle="--", linewidth=1.2,
                  label=f"{label}: estimated")
    _plot(ax_load, ms, window["load_torque_est"], envelope=True, color=colour, linewidth=0.9,
          label=rf"{label}: $\hat{{T}}_L$")


def _load_step_text(window: pd.DataFrame) -> str:
    """The load step as text, e.g. ``T_L 0 → 3 N·m``."""
    load = window["load_torque"].to_numpy(dtype=float)
    return rf"$T_L$ {load[0]:g} → {load[-1]:g} N·m"


def _load_window(frame: pd.DataFrame) -> tuple[FloatArray, pd.DataFrame]:
    """Time in ms from the load step and the rows within :data:`LOAD_ZOOM_S` of it."""
    t = _time(frame)
    step = load_step_time(frame)
    if step is None:
        raise ValueError("the run has no load step")
    shown = (t >= step + LOAD_ZOOM_S[0]) & (t <= step + LOAD_ZOOM_S[1])
    return 1e3 * (t[shown] - step), frame[shown]


def _mode_axes(ax: Axes, t: FloatArray, mode: NDArray[Any]) -> None:
    """Draw the start-up mode as a step line with the mode names as y ticks (those of the
    occasional modes only if they occur)."""
    runs = _mode_runs(t, mode)
    x = [start for start, _, _ in runs] + [runs[-1][1]]
    y = [value for _, _, value in runs] + [runs[-1][2]]
    ax.step(x, y, where="post", color="k", linewidth=1.2)
    names = MODE_NAMES | {value: name for value, name in OCCASIONAL_MODE_NAMES.items()
                          if value in y}
    ax.set_yticks(list(names), list(names.values()))
    ax.set_ylim(min(names) - 0.5, max(names) + 0.5)


def _shade_modes(ax: Axes, t: FloatArray, mode: NDArray[Any]) -> None:
    """Shade each run of equal start-up mode in its colour."""
    for start, stop, value in _mode_runs(t, mode):
        ax.axvspan(start, stop, color=_MODE_COLOURS.get(value, "0.5"), alpha=0.12, linewidth=0)


def _mode_runs(t: FloatArray, mode: NDArray[Any]) -> list[tuple[float, float, int]]:
    """``(start, stop, mode)`` of each run of equal mode; the last one stops at the last sample."""
    starts = np.concatenate(([0], np.flatnonzero(np.diff(mode)) + 1))
    stops = np.append(starts[1:], mode.size - 1)
    return [(float(t[a]), float(t[b]), int(mode[a])) for a, b in zip(starts, stops, strict=True)]


def _stack_and_zoom(rows: int) -> tuple[Figure, list[Axes], Axes]:
    """A figure with ``rows`` stacked axes sharing time above one axes of its own, the zoom."""
    fig = Figure(figsize=(_WIDTH_IN, 1.2 + _ROW_HEIGHT_IN * (rows + 1)), layout="constrained")
    grid = fig.add_gridspec(rows + 1, 1)
    first = fig.add_subplot(grid[0])
    stack = [first] + [fig.add_subplot(grid[k], sharex=first) for k in range(1, rows)]
    return fig, stack, fig.add_subplot(grid[rows])


def _label_time(axes: list[Axes], label: str = _TIME_LABEL) -> None:
    """Label the time axis of every axes and show its tick labels (shared axes hide them)."""
    for ax in axes:
        ax.set_xlabel(label)
        ax.tick_params(axis="x", labelbottom=True)


def _mark_events(ax: Axes, frame: pd.DataFrame, *, text: bool) -> None:
    """Dotted lines at the hand-over and the load step, named at the top if ``text``."""
    events = (("hand-over", handover_time(frame)), ("load step", load_step_time(frame)))
    for name, time in events:
        if time is None or time <= float(frame["t"].iloc[0]):
            continue
        ax.axvline(time, **_EVENT)
        if text:
            ax.text(time, 0.98, f" {name}", transform=ax.get_xaxis_transform(), ha="left",
                    va="top", fontsize="small", color="0.25")


def _share_ylim(axes: list[Axes]) -> None:
    """Give every axes the union of their y ranges."""
    lows, highs = zip(*(ax.get_ylim() for ax in axes), strict=True)
    for ax in axes:
        ax.set_ylim(min(lows), max(highs))


def _timing(frame: pd.DataFrame) -> ScenarioTiming:
    """Scenario timing read from the frame, for the metrics' windows.

    The speed step is the first change of ``speed_ref_rpm``; a reference that never changes was
    applied at the first sample to the drive at its first recorded speed (a start from rest).
    """
    t = _time(frame)
    ref = frame["speed_ref_rpm"].to_numpy(dtype=float)
    change = _first_change(t, ref)
    if change is None:
        step, initial = float(t[0]), float(frame["speed_rpm"].iloc[0])
    else:
        step, initial = change, float(ref[0])
    return ScenarioTiming(step, initial, float(ref[-1]), load_step_time(frame))


def _overshoot(frame: pd.DataFrame, column: str) -> float:
    """Overshoot of a speed column, in % of the step, as the metrics define it."""
    t = _time(frame)
    response = _step_response(t, frame[column].to_numpy(dtype=float), _timing(frame))[1]
    return _overshoot_pct(response)


def _final_error_label(symbol: str, estimate: FloatArray, truth: float) -> str:
    """Legend label of an RLS estimate with its last finite value's error against the truth."""
    finite = estimate[np.isfinite(estimate)]
    if finite.size == 0 or truth == 0.0:
        return f"{symbol} (RLS)"
    return f"{symbol} (RLS), final {100.0 * (finite[-1] / truth - 1.0):+.1f} % of true"


def _case_label(case: str, pi_label: str) -> str:
    """Display name of a case."""
    return {PI_CASE: pi_label, MMRAS_CASE: "MMRAS"}.get(case, case)


def _first_change(t: FloatArray, values: FloatArray) -> float | None:
    """Time of the first sample whose value differs from the first one; ``None`` if none."""
    changed = np.flatnonzero(values != values[0])
    return float(t[changed[0]]) if changed.size else None


def _time(frame: pd.DataFrame) -> FloatArray:
    """The time column, s."""
    return frame["t"].to_numpy(dtype=float)


def _wrap(angle: FloatArray) -> FloatArray:
    """Angle wrapped into [−π, π)."""
    return np.remainder(angle + math.pi, 2.0 * math.pi) - math.pi


def _rms(values: FloatArray) -> float:
    """Root mean square of the finite values; NaN if there are none."""
    finite = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(finite**2))) if finite.size else math.nan


def _max(values: FloatArray) -> float:
    """Largest value of the finite values; NaN if there are none."""
    finite = values[np.isfinite(values)]
    return float(np.max(finite)) if finite.size else math.nan


def _mean(values: FloatArray) -> float:
    """Mean of the finite values; NaN if there are none."""
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else math.nan


def _peak_to_peak(values: FloatArray) -> float:
    """Maximum minus minimum of the finite values; NaN if there are none."""
    finite = values[np.isfinite(values)]
    return float(np.ptp(finite)) if finite.size else math.nan
