"""Leg duties as the legs' states over a PWM period (bldcsim.fmu.leg_duties): centre-aligned,
complementary, each turn-on a dead time after the other switch's turn-off."""

import pytest

from bldcsim.fmu.leg_duties import leg_changes, period_segments
from bldcsim.model.inverter import LEG_LOWER, LEG_OFF, LEG_UPPER

PERIOD = 50e-6


def _on_time(segments, leg: int, state: int) -> float:
    return sum(duration for _, duration, legs in segments if legs[leg] == state)


def test_the_upper_switch_is_on_for_the_duty_about_the_period_s_middle():
    assert leg_changes(0.3, PERIOD, 0.0) == [(0.0, LEG_LOWER), (pytest.approx(17.5e-6), LEG_OFF),
                                              (pytest.approx(17.5e-6), LEG_UPPER),
                                              (pytest.approx(32.5e-6), LEG_OFF),
                                              (pytest.approx(32.5e-6), LEG_LOWER)]
    segments = period_segments((0.3, 0.0, 1.0), PERIOD, 0.0)
    assert sum(duration for _, duration, _ in segments) == pytest.approx(PERIOD, rel=1e-12)
    assert _on_time(segments, 0, LEG_UPPER) == pytest.approx(0.3 * PERIOD, rel=1e-12)
    assert _on_time(segments, 1, LEG_LOWER) == pytest.approx(PERIOD, rel=1e-12)
    assert _on_time(segments, 2, LEG_UPPER) == pytest.approx(PERIOD, rel=1e-12)
    starts = [start for start, _, _ in segments]
    assert starts == sorted(starts) and all(duration > 0 for _, duration, _ in segments)


def test_each_turn_on_waits_the_dead_time_and_the_leg_is_open_meanwhile():
    dead = 1e-6
    segments = period_segments((0.5, 0.2, 0.01), PERIOD, dead)
    for leg, duty in enumerate((0.5, 0.2)):
        assert _on_time(segments, leg, LEG_UPPER) == pytest.approx(duty * PERIOD - dead)
        assert _on_time(segments, leg, LEG_OFF) == pytest.approx(2 * dead)
        assert _on_time(segments, leg, LEG_LOWER) == pytest.approx((1 - duty) * PERIOD - dead)
    # A duty shorter than the dead time never turns its upper switch on: the leg stays open
    # from the lower switch's turn-off until a dead time after the upper's would-be turn-off.
    assert _on_time(segments, 2, LEG_UPPER) == 0.0
    assert _on_time(segments, 2, LEG_OFF) == pytest.approx(0.01 * PERIOD + dead)
