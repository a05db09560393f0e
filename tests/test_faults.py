"""Injected faults: every kind runs to a true verdict, and does what it says to the plant."""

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


def _run(kind: str, **extra) -> bldcsim.Result:
    fault = {"kind": kind, "time": FAULT_TIME_S, **KINDS[kind]}
    return bldcsim.simulate(bldcsim.load_config("paper", {
        "faults": [fault], "simulation.duration": 1.6, "control.speed_controller": "pi",
        **extra}))


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("sensorless", [True, False])
def test_every_fault_kind_ends_in_a_verdict_that_names_it(kind, sensorless):
    result = _run(kind, **{"control.sensorless": sensorless, "sensors.position": "hall"})
    assert result.status in ("ok", "not_tracking", "start_failed", "tripped", "diverged")
    assert f"{kind} (" in result.reason and "at 1.2 s" in result.reason
    if result.status == "ok":
        assert result.reason.startswith("rode through the injected faults")
        assert abs(result.metrics["final_speed_rpm"] - 1500.0) < 15.0


def test_an_open_phase_carries_no_current_and_the_drive_does_not_ride_through():
    result = _run("open_phase")
    frame = result.frame
    after = frame.t >= FAULT_TIME_S + 20e-6
    assert np.all(frame.i_a[after] == 0.0)
    assert frame.i_a[frame.t < FAULT_TIME_S].abs().max() > 3.0
    # On two phases the paper drive loses speed under its 3 N·m: the verdict says so.
    assert result.status == "not_tracking"
    assert result.metrics["final_speed_rpm"] < 1400.0


def test_an_open_upper_switch_never_connects_its_phase_to_the_positive_rail():
    frame = _run("open_switch").frame
    before, after = frame[frame.t < FAULT_TIME_S], frame[frame.t >= FAULT_TIME_S]
    vdc = 300.0
    assert ((before.v_a == vdc) & (before.i_a > 3.0)).any()  # it drove current before
    # After it a positive current of phase a can only be the lower diode's (v_a at the lower
    # rail): the switch that would drive it from the positive rail is gone.
    assert (after.v_a[after.i_a > 1e-9] <= 0.0).all()
    assert not ((after.v_a >= vdc) & (after.i_a > 0.0)).any()
    assert after.i_a.min() < -3.0  # the lower switch still works


def test_a_stuck_hall_sensor_fails_the_hall_drive_and_not_the_sensorless_one():
    sensored = _run("hall_stuck", **{"control.sensorless": False, "sensors.position": "hall"})
    assert sensored.status == "not_tracking"
    sensorless = _run("hall_stuck", **{"sensors.position": "hall"})
    assert sensorless.status == "ok"


def test_a_supply_sag_ramps_the_link_down():
    frame = _run("dc_voltage_sag").frame
    v = frame.v_dc.to_numpy()
    t = frame.t.to_numpy()
    assert np.all(v[t < FAULT_TIME_S] == 300.0)
    halfway = np.argmin(np.abs(t - (FAULT_TIME_S + 0.025)))
    assert v[halfway] == pytest.approx(225.0, abs=1.0)
    assert np.all(v[t >= FAULT_TIME_S + 0.0501] == 150.0)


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
