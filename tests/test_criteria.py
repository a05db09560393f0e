"""The paper's criteria apply by what the scenario is, over named windows, never flattering."""

import math

import bldcsim
from bldcsim.analysis.criteria import paper_criteria

PAPER = bldcsim.load_config("paper")


def _by_metric(criteria, case="pi"):
    return {c.metric: c for c in criteria if c.case == case}


def _passing_metrics() -> dict[str, float]:
    return {"final_speed_rpm": 1500.0, "load_dip_pct": 3.0, "torque_ripple_pp_nm": 0.6,
            "emf_q_peak_v": 83.8, "emf_rms_error_pct": 3.0, "emf_lag_deg": 1.0,
            "sector_mismatch_pct": 0.1, "inertia_error_pct": 0.0, "damping_error_pct": 0.0,
            "inertia_drift_pct": 0.0, "load_torque_settle_s": 0.01,
            "torque_est_ripple_pp_nm": 0.6, "torque_est_mean_error_nm": 0.0,
            "speed_est_rms_error_rpm": 0.5, "speed_est_peak_error_rpm": 12.0,
            "overshoot_pct": 1.0}


def test_on_the_paper_scenario_every_criterion_applies_and_names_its_window():
    criteria = paper_criteria({"pi": _passing_metrics()}, PAPER)
    assert criteria and all(c.passed for c in criteria)
    assert all(c.window and not c.window.startswith("n/a") for c in criteria)


def test_the_emf_lag_is_judged_on_both_sides():
    metrics = _passing_metrics() | {"emf_lag_deg": -4.0}
    assert _by_metric(paper_criteria({"pi": metrics}, PAPER))["emf_lag_deg"].passed is False


def test_a_nan_metric_fails_where_the_criterion_applies():
    metrics = _passing_metrics() | {"load_torque_settle_s": math.nan}
    assert _by_metric(paper_criteria({"pi": metrics}, PAPER))["load_torque_settle_s"].passed \
        is False


def test_without_the_rls_its_criteria_do_not_apply():
    scenario = bldcsim.load_config("paper", {"observer.rls.enabled": False})
    criteria = _by_metric(paper_criteria({"pi": _passing_metrics()}, scenario))
    for metric in ("inertia_error_pct", "damping_error_pct", "inertia_drift_pct"):
        assert criteria[metric].passed is None
        assert criteria[metric].window == "n/a: observer.rls.enabled differs from the paper's"
    assert criteria["emf_rms_error_pct"].passed is True


def test_a_sensored_run_is_judged_on_the_drive_criteria_only():
    scenario = bldcsim.load_config("paper", {"control.sensorless": False})
    criteria = _by_metric(paper_criteria({"pi": _passing_metrics()}, scenario))
    assert criteria["final_speed_rpm"].passed is True
    assert criteria["emf_rms_error_pct"].passed is None


def test_another_motor_gets_no_paper_criteria_whatever_its_name():
    scenario = bldcsim.load_config("paper", {"motor.ke": 0.3})
    assert paper_criteria({"pi": _passing_metrics()}, scenario) == []
    renamed = bldcsim.load_config("paper", {"name": "mine"})
    assert paper_criteria({"pi": _passing_metrics()}, renamed)  # same drive, other name


def test_the_rls_never_running_gives_no_inertia_error(run_paper):
    result = run_paper(observer__rls__enabled=False)
    assert math.isnan(result.metrics["inertia_error_pct"])
    assert math.isnan(result.metrics["damping_error_pct"])
