"""Named slots of a part's state (``bldcsim.state_layout``) and the start-up's laid out by them."""

import numpy as np
import pytest
from numba import njit

from bldcsim.control import emf_position as ep
from bldcsim.control import loss_of_sync as ls
from bldcsim.control import rls
from bldcsim.control import startup as su
from bldcsim.control import supervisor as sv
from bldcsim.state_layout import slots, view

Floats, FLOATS = slots("Floats", __name__, "SPEED READINGS ANGLE", {"READINGS": 3})
Ints, INTS = slots("Ints", __name__, "MODE COUNT")


def test_the_slots_follow_the_names_and_a_block_takes_its_length():
    assert [(slot.name, int(slot)) for slot in Floats] == [("SPEED", 0), ("READINGS", 1),
                                                            ("ANGLE", 4)]
    assert (FLOATS, INTS) == (5, 2)
    with pytest.raises(ValueError, match="given twice"):
        slots("Bad", __name__, "A B A")
    with pytest.raises(ValueError, match="a block of no slot"):
        slots("Bad", __name__, "A B", {"C": 2})


@njit(cache=True)
def _step(floats, ints, reading: float) -> None:
    floats[Floats.READINGS + ints[Ints.COUNT]] = reading
    ints[Ints.COUNT] += 1
    floats[Floats.SPEED] = floats[Floats.READINGS:Floats.READINGS + ints[Ints.COUNT]].sum()


def test_compiled_code_indexes_by_name_and_the_view_reads_it_back():
    floats, ints = np.zeros(FLOATS), np.zeros(INTS, np.int64)
    _step(floats, ints, 1.5)
    _step(floats, ints, 2.0)
    assert view(floats, Floats) == {"SPEED": 3.5, "READINGS": [1.5, 2.0, 0.0], "ANGLE": 0.0}
    assert view(ints, Ints) == {"MODE": 0, "COUNT": 2}
    assert isinstance(view(ints, Ints)["COUNT"], int)


def test_the_start_up_keeps_its_counts_flags_and_mode_in_integers():
    state = su.new_startup_state(detect=True)
    assert state.ints.dtype == np.int64 and state.floats.dtype == np.float64
    ints = view(state.ints, su.Ints)
    assert (ints["MODE"], ints["DIRECTION"], ints["DETECTION_ALLOWED"]) == (sv.WAITING, 1, 1)
    su.follow_reference(state, -1)
    ints = view(state.ints, su.Ints)
    assert (ints["MODE"], ints["DIRECTION"]) == (sv.DETECTING, -1)
    assert len(view(state.floats, su.Floats)["READINGS"]) == 12


def test_the_loss_of_sync_detection_counts_its_restarts_in_integers():
    state = ls.new_loss_of_sync_state()
    assert ls.react(state, 1, ls.SYNC_LOSS_CROSSINGS)
    assert not ls.react(state, 1, ls.SYNC_LOSS_ESTIMATES)
    assert view(state.ints, ls.Ints) == {"SUSPECT_STEPS": 0, "COAST_STEPS": 0, "RESTARTS": 1,
                                         "TRIPPED": 1, "CAUSE": ls.SYNC_LOSS_ESTIMATES}
    assert ls.protection(state) != 0


def test_the_crossing_detector_keeps_its_sector_sense_counts_and_flags_in_integers():
    import bldcsim
    from bldcsim.build import controller_params
    from bldcsim.control import floating_phase as fp
    from bldcsim.control import zero_crossing as zc

    params = controller_params(bldcsim.load_config("paper", {
        "control.sensorless": True, "control.commutation": "six_step",
        "control.position": "zero_crossing"})).position
    state = zc.new_zero_crossing_state(params, np.full(64, np.nan))
    assert state.ints.dtype == np.int64 and state.floats.dtype == np.float64
    assert {"TRACKING", "SENSE", "SECTOR", "GOOD_STREAK", "CROSSED"} <= set(zc.Ints.__members__)
    assert not {"OFFSET", "CROSSING_TIME", "FLUX"} & set(zc.Ints.__members__)
    # Started at rest in reverse: tracking, its sense, and the sector whose middle lies up to
    # 60° ahead in that sense (its crossing next), not yet crossed.
    state.ints[zc.Ints.DIRECTION] = -1
    theta_e = 1.0
    zc.start(params, state, theta_e, 0.0)
    ints = view(state.ints, zc.Ints)
    assert (ints["TRACKING"], ints["SENSE"], ints["CROSSED"]) == (1, -1, 0)
    middle = fp.SECTOR1_MIDDLE + (ints["SECTOR"] - 1) * fp.SECTOR_WIDTH
    ahead = (theta_e - middle) % (2.0 * np.pi)
    assert 0.0 <= ahead < fp.SECTOR_WIDTH
    assert isinstance(view(state.floats, zc.Floats)["REST_DISTANCE"], float)


def test_the_speed_loop_counts_its_samples_and_knows_its_speed_in_integers():
    import bldcsim
    from bldcsim.control.speed_loop import Loop, LoopInts
    from bldcsim.simulation import CompiledRun

    run = CompiledRun(bldcsim.load_config("paper", {"control.sensorless": False,
                                                    "simulation.duration": 0.01}))
    loop = run.loop.controller.speed_loop
    assert loop.ints.dtype == np.int64 and view(loop.ints, LoopInts) == {
        "SAMPLES": 0, "SPEED_VALID": 0}
    run.advance(75)  # 1.5 ms: a speed-loop instant (1 ms) passed, the encoder's speed known
    assert view(loop.ints, LoopInts)["SPEED_VALID"] == 1
    floats = view(loop.floats, Loop)
    assert floats["SPEED_REF"] > 0.0 and floats["SPEED_EST"] == floats["SPEED_EST"]  # (no NaN)


def test_the_rls_starts_from_the_nominal_shaft_with_its_counts_in_integers():
    state = rls.new_rls_state(inertia=0.02, damping=0.004, torque_limit=10.0,
                              output_noise=2.0, emf_bias=0.5)
    floats = view(state.floats, rls.Rls)
    assert floats["THETA"] == pytest.approx([0.2, 50.0, 0.0, 0.0], rel=1e-12)  # B/J, 1/J
    # The prior covariance: (standard deviation / output noise)² on the diagonal only.
    covariance = np.array(floats["COVARIANCE"]).reshape(rls.N, rls.N)
    assert np.diag(covariance) == pytest.approx([0.01, 625.0, 62500.0, 0.0625], rel=1e-12)
    assert np.count_nonzero(covariance - np.diag(np.diag(covariance))) == 0
    assert state.ints.dtype == np.int64
    assert view(state.ints, rls.RlsInts) == {name: 0 for name in (
        "STARTED", "FROZEN", "SETTLED_STEPS", "LOCKED_STEPS", "RESTARTING", "SCALE_SAMPLES")}


def test_the_emf_position_keeps_whether_its_speed_filter_started_in_an_integer():
    state = ep.new_emf_position_state()
    ep.rotation_sense(state, 30.0, 1, 20e-6)
    assert view(state.ints, ep.EmfInts) == {"SPEED_FILTER_STARTED": 1}
    assert view(state.floats, ep.Emf)["SPEED_FILTERED"] == 30.0
    ep.restart_rotation_sense(state)
    assert state.ints[ep.EmfInts.SPEED_FILTER_STARTED] == 0
