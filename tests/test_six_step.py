"""Six-step commutation with a centre-aligned 20 kHz PWM, on the paper's motor with Halls."""

import math

import numpy as np
import pytest

import bldcsim
from bldcsim.analysis.commutation import commutation_timing_errors
from bldcsim.build import controller_params
from bldcsim.config import ConfigError
from bldcsim.control.six_step import commutation_share

PWM_HZ = 20e3
SIX_STEP = {"control.sensorless": False, "sensors.position": "hall",
            "control.commutation": "six_step", "control.pwm.frequency": PWM_HZ,
            "control.control_period": 1.0 / PWM_HZ}
MODES = ("high_side", "low_side", "complementary")


@pytest.mark.parametrize("mode", MODES)
def test_each_mode_holds_1500_rpm_through_the_load_step(mode):
    result = bldcsim.simulate(bldcsim.load_config("paper", SIX_STEP | {
        "control.pwm.mode": mode, "load.time": 0.5, "simulation.duration": 1.0}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=3.0)


@pytest.fixture(scope="module")
def steady_run():
    """1500 rpm under the 3 N·m load, high-side PWM, logged every 1 µs."""
    return bldcsim.simulate(bldcsim.load_config("paper", SIX_STEP | {
        "simulation.initial_speed_rpm": 1500.0, "reference.initial_speed_rpm": 1500.0,
        "load.kind": "constant", "simulation.duration": 0.12, "simulation.log_period": 1e-6}))


@pytest.fixture(scope="module")
def steady(steady_run):
    """The steady run's settings and its frame from 0.08 s on."""
    frame = steady_run.frame
    return steady_run.settings, frame[frame.t >= 0.08]


def _periods(settings, frame):
    """The PWM periods (rows of 50 samples 1 µs apart, from one control instant to the next)."""
    substeps = round(settings.control.control_period / settings.simulation.log_period)
    rows = len(frame) // substeps
    return substeps, {name: frame[name].to_numpy()[:rows * substeps].reshape(rows, substeps)
                      for name in ("i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "sector")}


def test_the_chopped_switch_runs_at_the_pwm_frequency(steady):
    settings, frame = steady
    vdc = settings.inverter.dc_voltage
    upper_on = np.column_stack([frame[f"v_{x}"].to_numpy() >= vdc - 1e-9 for x in "abc"])
    # One on-pulse of the chopped switch per period, centred on the control instant: the
    # intervals between the rising edges of each upper switch. (After each commutation the new
    # pair's current rises at full duty for a few periods, which have no edge: 2 % of them.)
    t = frame.t.to_numpy()
    intervals = np.concatenate([np.diff(t[1:][upper_on[1:, x] & ~upper_on[:-1, x]])
                                for x in range(3)])
    assert len(intervals) > 700  # 0.04 s at 20 kHz
    assert 1.0 / np.median(intervals) == pytest.approx(PWM_HZ, rel=0.02)
    assert np.mean(intervals < 1.5 / PWM_HZ) > 0.9
    periods = (t[-1] - t[0]) * PWM_HZ
    edges = len(intervals) + 3  # each switch's first edge has no interval before it
    assert 1.0 - edges / periods == pytest.approx(0.02, abs=0.006)  # periods at full duty


def _pair_ripples(settings, frame):
    """Per period inside a sector: the chopped pair's current ripple p-p, and the p-p
    ``Vdc·D·(1 − D)/(2·L_s·f)`` of its duty D (from the upper switch's on-samples)."""
    substeps, periods = _periods(settings, frame)
    vdc, l_s = settings.inverter.dc_voltage, settings.motor.inductance
    inside = np.all(periods["sector"] == periods["sector"][:, :1], axis=1)
    ripples, expected = [], []
    for row in np.flatnonzero(inside):
        on = np.column_stack([periods[f"v_{x}"][row] >= vdc - 1e-9 for x in "abc"])
        up = int(np.argmax(on.sum(axis=0)))
        duty = on[:, up].mean()
        current = periods[f"i_{'abc'[up]}"][row]
        ripples.append(current.max() - current.min())
        expected.append(vdc * duty * (1.0 - duty) / (2.0 * l_s * PWM_HZ))
    return np.array(ripples), np.array(expected)


def test_the_current_ripple_is_the_pwm_ripple_of_the_pair(steady):
    # Over a period inside a sector the pair current rises by (Vdc − u)·D·T/(2·L_s) in the
    # on-time, u = D·Vdc the pair's mean voltage: p-p = Vdc·D·(1 − D)/(2·L_s·f).
    ripples, expected = _pair_ripples(*steady)
    assert len(ripples) > 500
    assert np.median(ripples) == pytest.approx(np.median(expected), rel=0.10)


def test_the_metrics_give_the_pwm_frequency_and_the_ripple(steady_run, steady):
    metrics = steady_run.metrics
    assert metrics["pwm_frequency_hz"] == pytest.approx(PWM_HZ, rel=0.02)
    _, expected = _pair_ripples(*steady)
    assert metrics["current_ripple_pp_a"] == pytest.approx(np.median(expected), rel=0.10)
    # On the flat tops the torque is 2·Ke·i of the pair: the PWM's torque ripple is the
    # current's times 2·Ke (0.11 against 0.107 N·m). The commutations' dips are most of the
    # rest: 0.42 of 0.54 N·m p-p.
    ke = steady_run.settings.motor.ke
    assert metrics["pwm_torque_ripple_pp_nm"] == pytest.approx(
        2.0 * ke * metrics["current_ripple_pp_a"], rel=0.10)
    assert metrics["pwm_torque_ripple_pp_nm"] == pytest.approx(0.11, abs=0.006)
    assert metrics["commutation_ripple_pp_nm"] == pytest.approx(0.42, abs=0.006)
    assert metrics["torque_ripple_pp_nm"] == pytest.approx(0.54, abs=0.006)
    total = metrics["torque_ripple_pp_nm"]
    assert 0.5 * total < metrics["commutation_ripple_pp_nm"] < total
    assert metrics["commutation_ripple_pp_nm"] + metrics["pwm_torque_ripple_pp_nm"] > 0.95 * total


@pytest.mark.parametrize("mode", ["complementary", "high_side"])
def test_only_complementary_pwm_returns_the_braking_current_to_the_link(mode):
    # A step down from 1500 to 500 rpm without load: complementary PWM brakes with a reversed
    # pair current, which flows back into the DC link; high-side PWM cannot reverse it (its
    # off-time would short the EMF) and coasts.
    result = bldcsim.simulate(bldcsim.load_config("paper", SIX_STEP | {
        "control.pwm.mode": mode, "simulation.initial_speed_rpm": 1500.0,
        "reference.initial_speed_rpm": 1500.0, "reference.speed_rpm": 500.0,
        "reference.time": 0.02, "load.kind": "none", "simulation.duration": 0.08}))
    frame = result.frame
    braking = frame[(frame.t > 0.025) & (frame.t < 0.05)]
    link_current = braking.i_dc.mean()
    slowing = (braking.speed_rpm.iloc[0] - braking.speed_rpm.iloc[-1]) / 0.025  # rpm/s
    if mode == "complementary":
        assert link_current < -1.0
        assert slowing > 20_000.0  # near the 8 N·m limit's 19 100 rpm/s, with the friction
    else:
        assert link_current > -1e-3
        assert slowing < 1_000.0  # friction alone: B·ω/J = 1 200 rpm/s at most


def _steady_rms_current(overrides: dict) -> float:
    """RMS phase current at 1500 rpm under the constant 3 N·m (from 0.15 s of 0.3 s)."""
    result = bldcsim.simulate(bldcsim.load_config("paper", SIX_STEP | {
        "simulation.initial_speed_rpm": 1500.0, "reference.initial_speed_rpm": 1500.0,
        "load.kind": "constant", "simulation.duration": 0.3, **overrides}))
    assert result.status == "ok", result.reason
    steady = result.frame[result.frame.t > 0.15]
    return float(np.sqrt((steady[["i_a", "i_b", "i_c"]] ** 2).to_numpy().mean()))


def test_misplaced_halls_cost_current_and_the_same_advance_gives_it_back():
    # Sensors 20° late (or early) commutate 20° off the EMF's flat tops: the same torque needs
    # 10 % (8.5 %) more RMS current. An advance of the same 20° puts the commutation back,
    # within 0.7 % (measured 0.02 %).
    nominal = _steady_rms_current({})
    for offset, cost, tolerance in ((20.0, 0.10, 0.006), (-20.0, 0.085, 0.0006)):
        misplaced = _steady_rms_current({"sensors.hall_offset_deg": offset})
        compensated = _steady_rms_current({"sensors.hall_offset_deg": offset,
                                           "control.pwm.advance_deg": offset})
        assert misplaced / nominal - 1.0 == pytest.approx(cost, abs=tolerance)
        assert compensated == pytest.approx(nominal, rel=0.007)


def test_a_hall_offset_shifts_the_code_by_that_angle():
    from bldcsim.model.faults import active_faults, no_faults
    from bldcsim.model.sensors import HallSensors, hall_state, read_position

    healthy = active_faults(0.0, no_faults())
    offset = np.radians(25.0)
    for theta_m in np.linspace(0.0, np.pi, 37):  # two pole pairs: θ_e = 2·θ_m
        reading = read_position(HallSensors(offset), theta_m, 2.0, healthy)
        assert reading.code == hall_state(2.0 * theta_m - offset)
    assert {read_position(HallSensors(offset), t, 2.0, healthy).code
            for t in np.linspace(0.0, np.pi, 37)} == {1, 2, 3, 4, 5, 6}


def test_once_the_pair_current_has_died_out_every_current_is_zero_and_the_phases_float():
    # Overshooting from a start at speed, the PI asks for no torque: a short pulse per period,
    # then the pair's current freewheels to zero and every phase but the lower switch's floats.
    # A residue of round-off handed on at each diode's blocking once made the phases clamp
    # and let go at every step, ±150 V on the floating terminal.
    frame = bldcsim.simulate(bldcsim.load_config("paper", SIX_STEP | {
        "simulation.initial_speed_rpm": 1500.0, "reference.initial_speed_rpm": 1500.0,
        "load.kind": "constant", "simulation.duration": 0.03,
        "simulation.log_period": 1e-6})).frame
    late = frame[frame.t > 0.02]
    currents = late[["i_a", "i_b", "i_c"]].abs().to_numpy()
    assert not np.any((currents > 0.0) & (currents < 1e-9))
    dead = late[(currents == 0.0).all(axis=1)]
    assert len(dead) > 0.3 * len(late)
    # With no current the terminals are the EMFs plus one common neutral voltage.
    for x, y in (("a", "b"), ("b", "c")):
        np.testing.assert_allclose(dead[f"v_{x}"] - dead[f"v_{y}"],
                                   dead[f"e_{x}"] - dead[f"e_{y}"], atol=1e-6)


@pytest.mark.parametrize("mode", ["high_side", "complementary"])
def test_the_papers_sensorless_drive_runs_on_the_six_step_stage(mode):
    # The SMO's angle and speed instead of the Halls, from standstill through the start-up and
    # the 3 N·m step at 1 s (the paper scenario with only the commutation stage changed).
    result = bldcsim.simulate(bldcsim.load_config("paper", {
        "control.commutation": "six_step", "control.control_period": 1.0 / PWM_HZ,
        "control.pwm.mode": mode}))
    assert result.status == "ok", result.reason
    assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=0.06)
    assert result.metrics["pwm_frequency_hz"] == pytest.approx(PWM_HZ, rel=0.02)
    assert result.metrics["emf_rms_error_pct"] == pytest.approx(7.3, abs=0.06)


def test_the_six_step_stage_runs_once_per_pwm_period_unless_told_otherwise():
    six_step = bldcsim.load_config("paper", {"control.commutation": "six_step"})
    assert six_step.control.control_period == pytest.approx(1.0 / 20e3, rel=1e-15)
    controller_params(six_step)  # the stage accepts it
    faster = bldcsim.load_config("paper", {"control.commutation": "six_step",
                                           "control.pwm.frequency": 40e3})
    assert faster.control.control_period == pytest.approx(1.0 / 40e3, rel=1e-15)
    assert bldcsim.load_config("paper").control.control_period == 20e-6  # the DTC's
    told = bldcsim.load_config("paper", {"control.commutation": "six_step",
                                         "control.control_period": 2e-5})
    with pytest.raises(ConfigError, match="control.control_period = 1/frequency"):
        controller_params(told)


def test_the_stage_commutates_at_its_instant_between_control_instants():
    # The EC 45 flat at 6000 rpm on its Halls: a sector of its 8 pole pairs lasts 4.2 PWM
    # periods at 20 kHz, so a commutation at the next control instant would come up to 14.4°
    # late. The stage predicts the instant from the Hall angle and speed and switches there
    # (the inverter's legs logged every 1 µs, 0.29° at this speed).
    settings = bldcsim.load_config("maxon_ec45_flat_24v", {
        "control.sensorless": False, "sensors.position": "hall",
        "control.commutation": "six_step", "control.pwm.frequency": 20e3,
        "control.control_period": 5e-5, "control.pwm.mode": "complementary",
        "reference.speed_rpm": 6000.0, "load.kind": "none",
        "simulation.initial_speed_rpm": 6000.0, "simulation.duration": 0.3,
        "simulation.log_period": 1e-6, "simulation.max_record_mb": 200.0})
    frame = bldcsim.simulate(settings).frame
    late = commutation_timing_errors(frame, 0.0, 0.15)
    assert frame.speed_rpm[frame.t > 0.15].mean() == pytest.approx(6000.0, rel=0.01)
    assert late.size == pytest.approx(0.15 * 100.0 * 8 * 6, rel=0.02)  # 100 rev/s, 48 a turn
    assert np.sqrt(np.mean(late**2)) < 0.2  # measured 0.17°
    assert np.abs(late).max() < 0.3  # measured 0.29°


def test_an_angle_held_for_an_overdue_edge_predicts_no_commutation_whatever_the_advance():
    # The Hall source holds its angle 1e-6 rad inside its sector while the next edge is
    # overdue; with a retard the advanced angle is then still 10° from its border, and at a
    # sector per period the prediction would commutate within the period, before the edge.
    omega_e = math.pi / 3.0 / 5e-5  # a sector per 50 µs period
    end_of_sector_1 = math.radians(210.0) - 1e-6
    for advance in (math.radians(-10.0), 0.0, math.radians(10.0)):
        assert commutation_share(end_of_sector_1, advance, 1.0, omega_e, 5e-5) == 1.0
    # Not held: 30° before the border, half a period, less the advance.
    middle = math.radians(180.0)
    assert commutation_share(middle, 0.0, 1.0, omega_e, 5e-5) == pytest.approx(0.5)
    assert commutation_share(middle, math.radians(-10.0), 1.0, omega_e, 5e-5) == pytest.approx(
        40.0 / 60.0)
    assert commutation_share(middle, 0.0, -1.0, -omega_e, 5e-5) == pytest.approx(0.5)
    assert commutation_share(middle, 0.0, 1.0, -omega_e, 5e-5) == 1.0  # turning the other way
