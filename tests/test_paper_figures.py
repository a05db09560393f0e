"""The reproductions of the paper's Figs 8–12 and the zoom figures, on synthetic runs."""

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from bldcsim.analysis.figures import save_figures
from bldcsim.analysis.paper_figures import (
    fig08_emf_q,
    fig09_emf_d,
    fig10_parameters,
    fig11_torque,
    fig12_speed,
    handover_time,
    load_step_time,
    observer_error,
    paper_figures,
    zoom_load_step,
    zoom_startup,
)
from bldcsim.control.supervisor import DETECTING, GO

DT = 2e-4
N = 3000  # 0.6 s
RPM = 1500.0
KE = 0.4
J = 0.004
B = 0.002
LOAD = 3.0
LOAD_TIME = 0.4
HANDOVER = 0.12
ALIGN_TIMES = (0.05, 0.1)  # end of the first and of the second alignment step
RAMP_END = 0.25
ANGLE_LAG = 0.02  # rad, estimated angle and EMF behind the truth
PI_OVERSHOOT_RPM = 15.0
PI_LABEL = "PI (anti-windup off)"
NAMES = [
    "fig08_emf_q",
    "fig09_emf_d",
    "fig10_parameters",
    "fig11_torque",
    "fig12_speed",
    "zoom_load_step",
    "zoom_startup",
    "observer_error",
]


def pulse(x, tau):
    """0 before x = 0, then rises to 1 at x = tau and decays."""
    y = np.clip(x, 0.0, None) / tau
    return y * np.exp(1.0 - y)


def synthetic_frame(case, *, load_time=LOAD_TIME, overshoot_rpm=0.0):
    """A recorded run: alignment, go, hand-over, ramp to 1500 rpm, then a 3 N·m load step.

    The speed peaks ``overshoot_rpm`` above the reference 20 ms after the ramp and dips at the
    load step; the estimates lag the truth by ``ANGLE_LAG`` and are NaN before the hand-over.
    """
    t = np.arange(N) * DT
    mode = np.select([t < ALIGN_TIMES[0], t < ALIGN_TIMES[1], t < HANDOVER], [0, 1, 2], 3)
    running = mode == 3
    speed = (
        RPM * np.clip((t - ALIGN_TIMES[1]) / (RAMP_END - ALIGN_TIMES[1]), 0.0, 1.0)
        + overshoot_rpm * pulse(t - RAMP_END, 0.02)
        - 30.0 * pulse(t - load_time, 0.01)
    )
    omega = speed * math.pi / 30.0
    theta = np.mod(np.cumsum(omega) * DT, 2 * math.pi)
    load = np.where(t >= load_time, LOAD, 0.0)
    ripple = 0.2 * (-1.0) ** np.arange(N)
    torque_ref = np.where(t < RAMP_END, 8.0, B * omega + load)
    decay = np.exp(-np.clip(t - HANDOVER, 0.0, None) / 0.05)
    phases = {k: KE * omega * np.cos(theta - k * 2 * math.pi / 3) for k in range(3)}
    mmras = case == "mmras"
    columns = {
        "t": t,
        "speed_rpm": speed,
        "speed_ref_rpm": np.full(N, RPM),
        "speed_est_rpm": np.where(running, speed + 0.5 * np.sin(300 * t), 0.0),
        "speed_emf_rpm": speed,
        "speed_model_rpm": RPM * (1 - decay) if mmras else np.full(N, np.nan),
        "torque": torque_ref + ripple,
        "torque_est": torque_ref + 0.9 * ripple + 0.01,
        "torque_ref": torque_ref,
        "load_torque": load,
        "load_torque_est": np.where(running, load * (1 - pulse(t - load_time, 0.01)), 0.0),
        "e_alpha": KE * omega * np.cos(theta),
        "e_beta": KE * omega * np.sin(theta),
        "e_alpha_est": np.where(running, KE * omega * np.cos(theta - ANGLE_LAG), np.nan),
        "e_beta_est": np.where(running, KE * omega * np.sin(theta - ANGLE_LAG), np.nan),
        "theta_e": theta,
        "theta_e_est": np.where(running, np.mod(theta - ANGLE_LAG, 2 * math.pi), math.pi / 2),
        "sector": 1 + (np.floor(theta / (math.pi / 3)).astype(int) % 6),
        "vector": 1 + (np.floor(theta / (math.pi / 3)).astype(int) % 6),
        "switch_events": np.arange(N) // 3,
        "inertia_est": J * (1 + 0.3 * decay * running),
        "damping_est": B * (1 - 0.2 * running),
        "mmras_theta1": 0.02 * (1 - decay) if mmras else np.full(N, np.nan),
        "mmras_theta2": 1.0 + 0.1 * (1 - decay) if mmras else np.full(N, np.nan),
        "mode": mode,
    }
    columns["sector_est"] = np.where(running, columns["sector"], 0)
    for k, phase in enumerate("abc"):
        columns[f"e_{phase}"] = phases[k]
        columns[f"i_{phase}"] = phases[k] / (KE * 40.0)
        columns[f"v_{phase}"] = 150.0 + phases[k]
    return pd.DataFrame(columns)


@pytest.fixture(scope="module")
def frames():
    return {
        "pi": synthetic_frame("pi", overshoot_rpm=PI_OVERSHOOT_RPM),
        "mmras": synthetic_frame("mmras"),
    }


@pytest.fixture(scope="module")
def figures(frames):
    return paper_figures(frames, inertia=J, damping=B, pi_label=PI_LABEL)


def data_axes(fig: Figure) -> list[Axes]:
    return [ax for ax in fig.axes if ax.has_data()]


def labelled_lines(ax: Axes) -> list[str]:
    return [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]


def line(ax: Axes, label_start: str):
    """The line of ``ax`` whose label starts with ``label_start``."""
    (found,) = [ln for ln in ax.get_lines() if ln.get_label().startswith(label_start)]
    return found


def test_paper_figures_returns_the_eight_figures_in_order(figures):
    assert list(figures) == NAMES
    assert all(isinstance(fig, Figure) for fig in figures.values())


@pytest.mark.parametrize("name", NAMES)
def test_every_axes_with_data_has_axis_labels_and_a_title(figures, name):
    axes = data_axes(figures[name])
    assert axes
    for ax in axes:
        assert ax.get_xlabel().strip(), f"{name}: axes {ax.get_title()!r} lacks an x label"
        assert ax.get_ylabel().strip(), f"{name}: axes {ax.get_title()!r} lacks a y label"
        assert ax.get_title().strip(), f"{name}: an axes has no title"


@pytest.mark.parametrize("name", NAMES)
def test_axes_with_several_lines_have_a_legend_naming_them(figures, name):
    for ax in data_axes(figures[name]):
        labels = labelled_lines(ax)
        if len(labels) < 2:
            continue
        legend = ax.get_legend()
        assert legend is not None, f"{name}: {ax.get_title()!r} has {labels} but no legend"
        assert set(labels) <= {text.get_text() for text in legend.get_texts()}


def test_saved_figures_are_png_files(figures, tmp_path):
    paths = save_figures(figures, tmp_path)
    assert [path.name for path in paths] == [f"{name}.png" for name in NAMES]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_events_are_read_from_the_frame(frames):
    frame = frames["mmras"]
    assert load_step_time(frame) == pytest.approx(LOAD_TIME, abs=DT)
    assert handover_time(frame) == pytest.approx(HANDOVER, abs=DT)
    assert load_step_time(frame.assign(load_torque=0.0)) is None
    assert handover_time(frame.assign(mode=0)) is None


@pytest.mark.parametrize("load_time", [LOAD_TIME, 0.5])
def test_emf_zoom_covers_three_periods_ending_at_the_load_step(load_time):
    frame = synthetic_frame("mmras", load_time=load_time)
    period = 60.0 / RPM  # one pole pair
    for fig, label in ((fig08_emf_q(frame), "$e_q$"), (fig09_emf_d(frame), "$e_d$")):
        real, estimated, zoom = fig.axes
        x = line(zoom, "real").get_xdata()
        assert x[-1] == pytest.approx(load_time, abs=DT)
        assert x[-1] - x[0] == pytest.approx(3 * period, abs=2 * DT)
        assert all(label in ax.get_ylabel() for ax in (real, estimated, zoom))


def test_emf_panels_show_e_q_as_alpha_and_e_d_as_minus_beta(frames):
    frame = frames["mmras"]
    q_real, q_estimated, _ = fig08_emf_q(frame).axes
    d_real, d_estimated, _ = fig09_emf_d(frame).axes
    # Fewer samples than MAX_POINTS: every sample is drawn.
    np.testing.assert_allclose(line(q_real, "real").get_ydata(), frame["e_alpha"])
    np.testing.assert_allclose(line(d_real, "real").get_ydata(), -frame["e_beta"])
    np.testing.assert_allclose(line(d_estimated, "estimated").get_ydata(), -frame["e_beta_est"])
    np.testing.assert_allclose(line(q_estimated, "estimated").get_ydata(), frame["e_alpha_est"])


def test_parameter_axes_span_zero_to_twice_the_truth(frames):
    damping_ax, inertia_ax = fig10_parameters(frames["mmras"], J, B).axes
    assert damping_ax.get_ylim() == pytest.approx((0.0, 2 * B))
    assert inertia_ax.get_ylim() == pytest.approx((0.0, 2 * J))
    assert line(damping_ax, "true B").get_ydata()[0] == pytest.approx(B)
    assert "-20.0 %" in line(damping_ax, r"$\hat{B}$").get_label()


def test_torque_zoom_is_20_ms_of_the_steady_state_after_the_load_step(frames):
    load_ax, zoom_ax = fig11_torque(frames["mmras"]).axes
    x = line(zoom_ax, r"$\hat{T}_e$").get_xdata()
    end = (N - 1) * DT
    assert x[0] == pytest.approx(LOAD_TIME + 0.7 * (end - LOAD_TIME), abs=DT)
    assert x[-1] - x[0] == pytest.approx(0.02, abs=DT)
    # 0.9 of a ±0.2 N·m ripple: 0.36 N·m peak to peak, mean error 0.01 N·m.
    assert "ripple 0.36 N·m p-p" in zoom_ax.get_title()
    assert "mean error 0.01 N·m" in zoom_ax.get_title()
    assert {r"$T_L$ (real)", r"$\hat{T}_L$ (estimated)"} <= set(labelled_lines(load_ax))


def test_fig12_shows_four_panels_with_the_paper_letters(frames):
    axes = fig12_speed(frames, PI_LABEL).axes
    titles = [ax.get_title() for ax in axes]
    assert [title[:3] for title in titles] == ["(a)", "(b)", "(c)", "(d)"]
    assert all(PI_LABEL in title for title in titles[:2])
    assert all("MMRAS" in title for title in titles[2:])
    has_model = ["MMRAS reference model" in labelled_lines(ax) for ax in axes]
    assert has_model == [False, False, True, True]
    assert len({ax.get_ylim() for ax in axes}) == 1


def test_fig12_legend_gives_the_overshoot(frames):
    axes = fig12_speed(frames, PI_LABEL).axes
    pct = 100.0 * PI_OVERSHOOT_RPM / RPM
    assert f"overshoot {pct:.2f} %" in line(axes[0], "real speed").get_label()
    assert "overshoot 0.00 %" in line(axes[2], "real speed").get_label()


@pytest.mark.parametrize(("case", "letters"), [("mmras", ["(c)", "(d)"]), ("pi", ["(a)", "(b)"])])
def test_fig12_with_one_case_shows_its_two_panels(frames, case, letters):
    axes = fig12_speed({case: frames[case]}, PI_LABEL).axes
    assert [ax.get_title()[:3] for ax in axes] == letters


def test_fig12_needs_a_known_case(frames):
    with pytest.raises(ValueError, match="mmras"):
        fig12_speed({"other": frames["pi"]}, PI_LABEL)


def test_paper_figures_with_only_the_mmras_run(frames):
    figs = paper_figures({"mmras": frames["mmras"]}, inertia=J, damping=B, pi_label=PI_LABEL)
    assert list(figs) == NAMES
    assert len(figs["fig12_speed"].axes) == 2


def test_load_step_zoom_is_centred_on_each_runs_load_step():
    load_times = {"pi": 0.45, "mmras": 0.5}
    frames = {case: synthetic_frame(case, load_time=time) for case, time in load_times.items()}
    speed_ax, load_ax = zoom_load_step(frames, pi_label=PI_LABEL).axes
    last = (N - 1) * DT
    for case, label in (("pi", PI_LABEL), ("mmras", "MMRAS")):
        trace = line(speed_ax, f"{label}: real")
        x, y = trace.get_xdata(), trace.get_ydata()
        assert x[0] == pytest.approx(-20.0, abs=1e3 * DT)
        end = min(150.0, 1e3 * (last - load_times[case]))
        assert x[-1] == pytest.approx(end, abs=2e3 * DT)
        assert x[np.argmin(y)] == pytest.approx(10.0, abs=1e3 * DT)  # the dip peaks 10 ms in
        assert "dip 2.00 %" in trace.get_label()
    assert speed_ax.get_xlabel() == "time from the load step (ms)"
    assert len(labelled_lines(load_ax)) == 3


def test_startup_zoom_ends_50_ms_after_the_handover_and_names_the_modes(frames):
    speed_ax, torque_ax, mode_ax = zoom_startup(frames["mmras"]).axes
    x = line(speed_ax, "real").get_xdata()
    assert x[0] == 0.0
    assert x[-1] == pytest.approx(HANDOVER + 0.05, abs=DT)
    assert speed_ax.get_xlim() == pytest.approx((0.0, x[-1]))
    names = [tick.get_text() for tick in mode_ax.get_yticklabels()]
    assert names == ["align 1", "align 2", "go", "running"]
    steps = mode_ax.get_lines()[0]
    assert list(steps.get_xdata()[1:4]) == pytest.approx([*ALIGN_TIMES, HANDOVER], abs=DT)
    assert f"{HANDOVER:.4f}" in speed_ax.get_title()
    assert len(mode_ax.patches) == 4  # one shaded span per mode


def test_a_start_from_the_initial_position_detection_is_named_so(frames):
    frame = frames["mmras"].copy()
    mode = frame["mode"].to_numpy().copy()
    mode[mode < GO] = DETECTING  # a detection where the alignment was
    frame["mode"] = mode
    speed_ax, _, mode_ax = zoom_startup(frame).axes
    names = [tick.get_text() for tick in mode_ax.get_yticklabels()]
    assert names == ["align 1", "align 2", "go", "running", "detect"]
    assert speed_ax.get_title().startswith("Sensorless start-up: initial position detection, go")
    assert max(mode_ax.get_ylim()) > DETECTING


def test_observer_error_is_wrapped_and_shown_while_running(frames):
    emf_ax, angle_ax, speed_ax = observer_error(frames["mmras"]).axes
    angle = angle_ax.get_lines()[0]
    assert angle.get_xdata()[0] == pytest.approx(HANDOVER, abs=DT)
    np.testing.assert_allclose(angle.get_ydata(), -math.degrees(ANGLE_LAG), atol=1e-9)
    emf = emf_ax.get_lines()[0].get_ydata()
    e_peak = KE * RPM * math.pi / 30.0
    assert np.max(emf) == pytest.approx(2 * e_peak * math.sin(ANGLE_LAG / 2), rel=1e-6)
    t = np.arange(N) * DT
    end = t[-1]
    steady = t >= LOAD_TIME + 0.7 * (end - LOAD_TIME)
    rms = np.sqrt(np.mean((0.5 * np.sin(300 * t[steady])) ** 2))
    assert f"steady-state RMS {rms:.3g} rpm" in speed_ax.get_lines()[0].get_label()
