"""Injected faults: each kind, on the sensorless paper drive and on its Hall-sensored one, ends
in the verdict it must and shows its effect on the plant: a phase that carries no current, a
speed that falls, a torque that ripples, a link voltage that ramps down.

The figures are those of the fault at 1.2 s under the paper's 3 N·m (its load step at 1.0 s),
1.6 s long, PI. Where a figure is asserted to its last digit it was checked to stay there when
the run is disturbed (the initial angle 0.001° off); where the run is chaotic under a fault (a
stuck Hall sensor, the sensorless drive's gain error), a bound that holds either way is.
"""

import functools

import numpy as np
import pytest

import bldcsim
from bldcsim.config import ConfigError

FAULT_TIME_S = 1.2
KINDS = {
    "open_switch": {"leg": "a", "switch": "upper"},
    "open_phase": {"phase": "a"},
    "hall_stuck": {"sensor": 1, "level": 1},
    "current_sensor_gain": {"phase": "b", "value": 1.2},
    "current_sensor_offset": {"phase": "b", "value": 0.5},
    "dc_voltage_sag": {"voltage": 150.0, "duration": 0.05},
}
DRIVES = {
    # The paper's sensorless drive on a motor that has Hall sensors (which it does not read).
    "sensorless": {"sensors.position": "hall"},
    # The same drive commutating on those Hall sensors.
    "hall": {"control.sensorless": False, "sensors.position": "hall"},
}
VERDICTS = {
    ("open_switch", "sensorless"): "not_tracking",
    ("open_switch", "hall"): "not_tracking",
    ("open_phase", "sensorless"): "not_tracking",
    ("open_phase", "hall"): "not_tracking",
    ("hall_stuck", "sensorless"): "ok",
    ("hall_stuck", "hall"): "not_tracking",
    ("current_sensor_gain", "sensorless"): "not_tracking",
    ("current_sensor_gain", "hall"): "ok",
    ("current_sensor_offset", "sensorless"): "ok",
    ("current_sensor_offset", "hall"): "ok",
    ("dc_voltage_sag", "sensorless"): "ok",
    ("dc_voltage_sag", "hall"): "ok",
}
RPM_QUOTED = 0.6
"""Tolerance of a speed quoted to the rpm: half its last digit, and a little more."""


@functools.cache
def _run(kind: str | None, drive: str = "sensorless") -> bldcsim.Result:
    faults = [] if kind is None else [{"kind": kind, "time": FAULT_TIME_S, **KINDS[kind]}]
    return bldcsim.simulate(bldcsim.load_config("paper", {
        "faults": faults, "simulation.duration": 1.6, "control.speed_controller": "pi",
        **DRIVES[drive]}))


def _after(result: bldcsim.Result):
    return result.frame[result.frame.t >= FAULT_TIME_S]


@pytest.mark.parametrize(("kind", "drive"), sorted(VERDICTS))
def test_every_fault_ends_in_its_verdict_which_names_it(kind, drive):
    result = _run(kind, drive)
    assert result.status == VERDICTS[kind, drive], result.reason
    assert f"{kind} (" in result.reason and "at 1.2 s" in result.reason
    if result.status == "ok":
        assert result.reason.startswith("rode through the injected faults")
    else:
        assert result.reason.endswith(")") and "(injected faults: " in result.reason


def test_without_a_fault_both_drives_hold_their_speed():
    # The runs the faults are set against.
    for drive in DRIVES:
        result = _run(None, drive)
        assert result.status == "ok" and result.reason == ""
        assert result.metrics["final_speed_rpm"] == pytest.approx(1500.0, abs=0.1)
        assert _after(result).speed_rpm.min() > 1499.0


@pytest.mark.parametrize(("drive", "final_rpm"), [("sensorless", 1111.7), ("hall", 1111.0)])
def test_an_open_phase_carries_no_current_and_the_drive_slows_on_two_phases(drive, final_rpm):
    result = _run("open_phase", drive)
    frame = result.frame
    after = frame.t >= FAULT_TIME_S + 20e-6  # from the next control instant on
    assert np.all(frame.i_a[after] == 0.0)
    assert frame.i_a[frame.t < FAULT_TIME_S].abs().max() > 3.0
    assert frame.i_b[after].abs().max() > 3.0  # the other two carry the load
    # Two phases cannot hold 1500 rpm under the 3 N·m: the mean over the steady window
    # (1.42–1.6 s) is 1112 rpm sensorless, 1111 rpm on the Halls.
    assert result.metrics["final_speed_rpm"] == pytest.approx(final_rpm, abs=RPM_QUOTED)


@pytest.mark.parametrize(("drive", "dip_s"), [("sensorless", 1.2182), ("hall", 1.219)])
def test_an_open_upper_switch_never_connects_its_phase_to_the_positive_rail(drive, dip_s):
    result = _run("open_switch", drive)
    frame = result.frame
    before, after = frame[frame.t < FAULT_TIME_S], frame[frame.t >= FAULT_TIME_S]
    vdc = 300.0
    assert ((before.v_a == vdc) & (before.i_a > 3.0)).any()  # it drove current before
    # After it a positive current of phase a can only be the lower diode's (v_a at the lower
    # rail): the switch that would drive it from the positive rail is gone.
    assert (after.v_a[after.i_a > 1e-9] <= 0.0).all()
    assert not ((after.v_a >= vdc) & (after.i_a > 0.0)).any()
    assert after.i_a.min() < -3.0  # the lower switch still works
    # The speed drops to 1392 rpm 18–19 ms after the fault, out of the 1 % band.
    assert after.speed_rpm.min() == pytest.approx(1392.0, abs=RPM_QUOTED)
    assert after.t.iloc[after.speed_rpm.argmin()] == pytest.approx(dip_s, abs=5e-4)


def test_a_stuck_hall_sensor_drives_the_hall_drive_backwards_and_not_the_sensorless_one():
    after = _after(_run("hall_stuck", "hall"))
    # Commutating on a wrong sector, the drive turns the rotor backwards against its
    # reference (to about -2000 rpm; where exactly depends on the run's smallest details).
    assert after.speed_rpm.min() < -1000.0
    assert after.i_a.abs().max() > 50.0  # no trip current is set: nothing stops it
    # The sensorless drive does not read the Halls: its record is the fault-free run's.
    sensorless, clean = _run("hall_stuck").frame, _run(None).frame
    for column in ("speed_rpm", "torque", "i_a", "i_b", "i_c"):
        np.testing.assert_array_equal(sensorless[column], clean[column])


def test_a_current_sensors_gain_fails_the_sensorless_drive_and_not_the_hall_one():
    result = _run("current_sensor_gain")
    # The observer's EMF and the DTC's torque estimate take phase b's 20 % too much: the
    # torque ripples 15.8 N·m peak to peak (0.67 without the fault) and the speed falls out of
    # its band (to 1349–1363 rpm on average over 1.42–1.6 s, chaotically).
    assert result.metrics["torque_ripple_pp_nm"] == pytest.approx(15.8, abs=0.06)
    assert result.metrics["final_speed_rpm"] < 1400.0
    hall, clean = _run("current_sensor_gain", "hall"), _run(None, "hall")
    # On its Halls the drive commutates right and rides through, its torque ripple up 1.7×.
    assert abs(hall.metrics["final_speed_rpm"] - 1500.0) < 1.0
    assert hall.metrics["torque_ripple_pp_nm"] > 1.4 * clean.metrics["torque_ripple_pp_nm"]


@pytest.mark.parametrize("drive", DRIVES)
def test_a_current_sensors_offset_ripples_the_torque_and_is_ridden_through(drive):
    result, clean = _run("current_sensor_offset", drive), _run(None, drive)
    # 0.5 A on phase b's reading: the torque estimate is off by a wave at the electrical
    # frequency, which the torque follows: its ripple doubles (2.1× sensorless, 2.8× on the
    # Halls), and the speed stays within 1 %.
    assert result.metrics["torque_ripple_pp_nm"] > 1.8 * clean.metrics["torque_ripple_pp_nm"]
    assert abs(result.metrics["final_speed_rpm"] - 1500.0) < 1.0


@pytest.mark.parametrize("drive", DRIVES)
def test_a_supply_sag_ramps_the_link_down_and_is_ridden_through(drive):
    result = _run("dc_voltage_sag", drive)
    frame = result.frame
    v = frame.v_dc.to_numpy()
    t = frame.t.to_numpy()
    assert np.all(v[t < FAULT_TIME_S] == 300.0)
    halfway = np.argmin(np.abs(t - (FAULT_TIME_S + 0.025)))
    assert v[halfway] == pytest.approx(225.0, abs=1.0)
    assert np.all(v[t >= FAULT_TIME_S + 0.0501] == 150.0)
    # Half the link still drives 1500 rpm under 3 N·m (2·Ke·ω + 2·R·I = 129 V): the speed
    # dips by less than 0.5 %.
    assert _after(result).speed_rpm.min() > 1492.5
    assert abs(result.metrics["final_speed_rpm"] - 1500.0) < 1.0


@pytest.mark.parametrize(("fault", "message"), [
    ({"kind": "open_phase", "time": 1.0}, "faults.0: kind 'open_phase' needs `phase`"),
    ({"kind": "open_phase", "time": 1.0, "phase": "a", "leg": "b"},
     "faults.0: kind 'open_phase' takes no `leg`"),
    ({"kind": "hall_stuck", "time": 1.0, "sensor": 4, "level": 1},
     "faults.0.sensor: must be <= 3"),
    ({"kind": "short", "time": 1.0}, "faults.0.kind: must be"),
])
def test_a_bad_fault_entry_is_one_clear_error(fault, message):
    with pytest.raises(ConfigError, match="^" + message):
        bldcsim.load_config("paper", {"faults": [fault]})
