"""Loss-of-synchronism detection, coast, catch and trip of the running sensorless drive."""

import functools
import math

import numpy as np
import pytest

import bldcsim
from bldcsim.build import controller_params
from bldcsim.control import loss_of_sync as ls
from bldcsim.control import supervisor as sv
from bldcsim.control.protection import PROTECTION_LOSS_OF_SYNC, PROTECTION_NAMES

RPM = math.pi / 30.0
# The plant's L 20 % below the controller's, with the observer's identification of L off: a
# drive that loses synchronism.
L_ERROR = {"motor.inductance": 0.0104, "control.motor.inductance": 0.013,
           "observer.identify_inductance": False, "simulation.duration": 3.0}


@functools.cache
def _run(preset: str, extra: tuple[tuple[str, object], ...] = ()) -> bldcsim.Result:
    overrides = {k: list(v) if isinstance(v, tuple) else v for k, v in extra}
    return bldcsim.simulate(bldcsim.load_config(preset, overrides))


def _entries(frame, mode: int) -> np.ndarray:
    """Times at which the recorded mode becomes ``mode``."""
    modes = frame["mode"].to_numpy()
    starts = np.flatnonzero((modes[1:] == mode) & (modes[:-1] != mode)) + 1
    return frame.t.to_numpy()[starts]


def _detector(preset: str = "paper"):
    """The paper drive's detection parameters: (torque limit, hand-over speed, params)."""
    params = controller_params(bldcsim.load_config(preset))
    return params.torque_limit, params.startup.handover_speed, params.loss_of_sync


def _feed(steps: int, torque_ref: float, torque_est: float, speed_est: float,
          emf_speed: float) -> int:
    """Periods until the detector fires on constant inputs (-1 if it does not)."""
    limit, handover, los = _detector()
    state = ls.new_loss_of_sync_state()
    for k in range(steps):
        if ls.sync_lost(state, torque_ref, torque_est, speed_est, emf_speed, limit, handover,
                        los.filter_weight, los.detection_steps):
            return k + 1
    return -1


def test_detection_time_derives_from_the_speed_observer_pole():
    _, _, los = _detector()
    assert los.detection_steps * 20e-6 == pytest.approx(0.5)  # 250/p_o, p_o = 500 rad/s
    assert los.filter_weight == pytest.approx(20e-6 / 0.02)
    assert los.retries == 2


def test_detector_fires_on_an_observer_claiming_speed_the_emf_does_not_show():
    # The observer at 1500 rpm, the EMF at 50 rpm, the torque loop on its reference.
    _, _, los = _detector()
    fired = _feed(3 * los.detection_steps, 0.4, 0.4, 1500 * RPM, 50 * RPM)
    assert los.detection_steps <= fired < 1.2 * los.detection_steps


def test_detector_fires_on_a_torque_estimate_that_does_not_follow_its_reference():
    _, _, los = _detector()
    fired = _feed(5 * los.detection_steps, 8.0, 1.0, 600 * RPM, 600 * RPM)
    assert los.detection_steps < fired < 2 * los.detection_steps


@pytest.mark.parametrize("speed_rpm", [1500.0, -1500.0, 160.0])
def test_detector_stays_quiet_on_consistent_estimates(speed_rpm):
    # 10 % speed error, the torque estimate 10 % short of the limit: within the margins.
    _, _, los = _detector()
    assert _feed(10 * los.detection_steps, math.copysign(8.0, speed_rpm),
                 math.copysign(7.2, speed_rpm), speed_rpm * RPM, 0.9 * abs(speed_rpm) * RPM) == -1


@pytest.mark.parametrize("controller", ["pi", "mmras"])
def test_inductance_error_is_detected_and_trips_after_the_retries(controller):
    result = _run("paper", (*L_ERROR.items(), ("control.speed_controller", controller)))
    frame = result.frame
    coasts = _entries(frame, sv.COASTING)
    handovers = _entries(frame, sv.RUNNING)

    def speed_at(t: float) -> float:
        return frame.speed_rpm[frame.t >= t].iloc[0]

    # The start-up hands over at 0.352 s on the false EMF (both laws).
    assert handovers[0] == pytest.approx(0.352, abs=6e-4)
    trip = frame.t[frame.protection == PROTECTION_LOSS_OF_SYNC].iloc[0]
    if controller == "pi":
        # The PI drive gets the rotor going and limps on at 1100–1410 rpm; it is lost at
        # 0.89 s and 1.44 s, at speed (1430 and 1270 rpm), caught each time 11 ms later, and
        # trips at 1.98 s. Where exactly moves with the run's smallest details.
        assert coasts[0] == pytest.approx(0.89, abs=0.015)
        assert coasts[1] == pytest.approx(1.44, abs=0.015)
        assert speed_at(coasts[0]) > 1000.0 and speed_at(coasts[1]) > 1000.0
        limping = frame[(frame.t > handovers[1] + 0.1) & (frame.t < coasts[1])].speed_rpm
        assert limping.min() > 1000.0 and limping.max() < 1500.0
        assert trip == pytest.approx(1.98, abs=0.02)
    else:
        # The MMRAS drive does not get the rotor going: lost 0.52 s after the hand-over with
        # the rotor all but still, handed over again at 1.22 s, lost at 1.72 s near standstill
        # (about −40 rpm), tripped at 2.57 s.
        assert coasts[0] - handovers[0] == pytest.approx(0.519, abs=6e-4)
        assert abs(speed_at(coasts[0])) < 5.0
        assert handovers[1] == pytest.approx(1.22, abs=0.006)
        assert coasts[1] == pytest.approx(1.72, abs=0.006)
        assert -100.0 < speed_at(coasts[1]) < 0.0
        assert trip == pytest.approx(2.57, abs=0.006)
    assert len(coasts) == 2  # two restarts, then the trip
    assert result.status == "tripped"
    assert "loss of synchronism" in result.reason
    tripped = frame[frame.protection == PROTECTION_LOSS_OF_SYNC]
    assert len(tripped) and frame.protection.iloc[-1] == PROTECTION_LOSS_OF_SYNC
    assert (tripped["mode"] == sv.TRIPPED).all()
    settled = tripped[tripped.t > tripped.t.iloc[0] + 0.01]  # legs off for good
    # (until the load drives the rotor so fast backwards that its EMF, 2·Ke·ω, exceeds the
    # link's 300 V and the diodes rectify it: the PI run's rotor reaches −3760 rpm by 3 s)
    below_link = settled[2.0 * 0.4 * settled.speed_rpm.abs() * RPM < 300.0]
    assert len(below_link) > 1000
    assert np.abs(below_link[["i_a", "i_b", "i_c"]].to_numpy()).max() < 1e-6
    assert PROTECTION_LOSS_OF_SYNC in PROTECTION_NAMES


# A current sensor whose gain doubles at 1.2 s: the sensorless drive loses synchronism at speed.
GAIN_FAULT = {"faults": [{"kind": "current_sensor_gain", "time": 1.2, "phase": "b",
                          "value": 2.0}], "simulation.duration": 2.0}


def test_a_doubled_current_gain_loses_the_drive_at_speed_and_the_rotor_is_caught():
    frame = bldcsim.simulate(bldcsim.load_config("paper", GAIN_FAULT)).frame
    coasts, handovers = _entries(frame, sv.COASTING), _entries(frame, sv.RUNNING)
    # Detected at 1.71 s, the rotor still turning at 1280–1500 rpm (where exactly is chaotic),
    # and caught from its EMF 11 ms later (the coast 2·L_s·I_max/Vdc + 10 ms).
    assert coasts[0] == pytest.approx(1.71, abs=0.006)
    caught = handovers[handovers > coasts[0]][0]
    assert caught - coasts[0] == pytest.approx(11e-3, abs=0.6e-3)
    assert frame.speed_rpm[frame.t >= coasts[0]].iloc[0] > 1100.0
    assert frame.speed_rpm[frame.t >= caught].iloc[0] > 1100.0


def test_coast_floats_the_legs_then_hands_back_or_catches():
    handover = _detector()[1]
    ends = []
    for frame in (_run("paper", (*L_ERROR.items(), ("control.speed_controller", "pi"))).frame,
                  _run("paper", (*L_ERROR.items(), ("control.speed_controller", "mmras"))).frame,
                  bldcsim.simulate(bldcsim.load_config("paper", GAIN_FAULT)).frame):
        coasting = frame[frame["mode"] == sv.COASTING]
        assert len(coasting) and (coasting.vector == 0).all()
        modes = frame["mode"].to_numpy()
        leaving = np.flatnonzero((modes[:-1] == sv.COASTING) & (modes[1:] != sv.COASTING)) + 1
        # A rotor that turns faster than the hand-over speed is caught from its EMF; one that
        # does not goes back to the start-up (waiting for the alignment, or aligning).
        for k in leaving:
            fast = abs(frame.speed_rpm.iloc[k]) * RPM > handover
            ends.append((fast, int(modes[k])))
            assert modes[k] == sv.RUNNING if fast else modes[k] in (sv.WAITING, sv.ALIGN_FIRST)
    assert {fast for fast, _ in ends} == {True, False}  # both reactions were seen


@pytest.mark.parametrize("preset,extra", [
    ("paper", (("control.speed_controller", "pi"),)),
    ("paper", (("control.speed_controller", "mmras"),)),
    ("paper", (("control.speed_controller", "mmras"), ("sensors.current_noise", 0.05),
               ("sensors.seed", 3))),
    ("maxon_ec45_flat_24v", ()),
    ("maxon_ec4pole32_48v", ()),
    ("paper", (("reference.kind", "table"), ("reference.table_time", (0.0, 1.0, 1.0001, 4.0)),
               ("reference.table_speed_rpm", (1500.0, 1500.0, -1500.0, -1500.0)),
               ("load.kind", "none"), ("simulation.duration", 3.0),
               ("control.speed_controller", "mmras"))),
])
def test_healthy_runs_never_detect_a_loss_of_sync(preset, extra):
    frame = _run(preset, extra).frame
    assert not (frame["mode"] == sv.COASTING).any()
    assert not frame.protection.any()


def test_detection_can_be_switched_off():
    result = _run("paper", (*L_ERROR.items(), ("control.speed_controller", "pi"),
                            ("protection.loss_of_sync", False)))
    assert not (result.frame["mode"] == sv.COASTING).any()
    assert not result.frame.protection.any()
