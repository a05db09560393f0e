"""Run a scenario's cases and write the run folder: settings, metrics, time series, figures, report.

Layout (User guide, "The run folder"): ``config.toml`` (fully resolved, re-runnable),
``metrics.json`` (``{"scenario": …, "cases": {case: {metric: value}}}``),
``timeseries-<case>.parquet``, ``figures/*.png`` and ``report.html``; ``metrics.json`` also carries
each case's verdict, ``"verdicts": {case: {"status": …, "reason": …}}``. Every file is written
atomically; an existing non-empty folder is never written into, so no earlier run is overwritten.
"""

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from bldcsim.analysis.criteria import paper_criteria
from bldcsim.analysis.departures import DEPARTURES
from bldcsim.analysis.figures import (
    FigureBuilders,
    backemf_figure,
    commutation_figure,
    currents_figure,
    save_figures,
    speed_figure,
    torque_figure,
)
from bldcsim.analysis.paper_figures import MMRAS_CASE, PI_CASE, paper_figures
from bldcsim.analysis.report import write_report
from bldcsim.config import ConfigError, Settings
from bldcsim.files import json_safe, write_text_atomic
from bldcsim.progress import progress_bar
from bldcsim.results import Result
from bldcsim.scenarios import settings_to_toml
from bldcsim.simulation import scenario_timing, simulate
from bldcsim.tuning.compile_ahead import compile_ahead

PROGRESS_DELAY_S = 2.0  # a progress bar appears only for runs longer than this


@dataclass(frozen=True)
class RunFolder:
    """What a run wrote."""

    folder: Path
    report: Path
    results: dict[str, Result]


def default_folder(settings: Settings, root: Path = Path("runs")) -> Path:
    """``runs/<scenario>-<timestamp>``."""
    return root / f"{settings.name}-{time.strftime('%Y%m%d-%H%M%S')}"


def with_controller(settings: Settings, controller: str) -> Settings:
    """The same settings with another speed controller (validated again)."""
    raw = settings.model_dump()
    raw["control"]["speed_controller"] = controller
    try:
        return Settings.model_validate(raw)
    except ValueError as error:
        raise ConfigError(f"--controller: unknown speed controller '{controller}'") from error


def run_cases(settings: Settings, controllers: Sequence[str], show_progress: bool = True
              ) -> dict[str, Result]:
    """Simulate the scenario once per speed controller (the loops the disk cache lacks
    compiled first side by side: :func:`bldcsim.tuning.compile_ahead.compile_ahead`)."""
    cases = {controller: with_controller(settings, controller) for controller in controllers}
    compile_ahead(list(cases.values()))
    results = {}
    for controller, case_settings in cases.items():
        with progress_bar(total=case_settings.simulation.duration, unit="sim-s",
                          delay=PROGRESS_DELAY_S, desc=controller, disable=not show_progress,
                          leave=False) as bar:
            def progress(done: float, _total: float, bar=bar) -> None:
                bar.update(done - bar.n)

            results[controller] = simulate(case_settings, progress)
    return results


def prepare_folder(folder: Path) -> Path:
    """Create ``folder``; refuse one that already holds files."""
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise ConfigError(f"--out: '{folder}' already exists and is not empty")
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    return folder


def write_run(settings: Settings, results: dict[str, Result], folder: Path) -> RunFolder:
    """Write every output of a finished run into ``folder`` (already prepared)."""
    settings_toml = settings_to_toml(settings)
    write_text_atomic(folder / "config.toml", settings_toml)
    metrics = {case: result.metrics for case, result in results.items()}
    verdicts = {case: {"status": result.status, "reason": result.reason}
                for case, result in results.items()}
    document = {"scenario": settings.name, "cases": metrics, "verdicts": verdicts}
    write_text_atomic(folder / "metrics.json", json.dumps(json_safe(document), indent=2) + "\n")
    for result in results.values():
        result.save_timeseries(folder)
    figures = _figures(settings, results)
    paths = save_figures(figures, folder / "figures")
    criteria = paper_criteria(metrics, settings)
    report = write_report(
        folder / "report.html",
        scenario=settings.name,
        settings_toml=settings_toml,
        metrics=metrics,
        figures={_caption(path.stem): path for path in paths},
        criteria=criteria,
        departures=DEPARTURES,
        verdicts=verdicts,
    )
    return RunFolder(folder, report, results)


def _figures(settings: Settings, results: dict[str, Result]) -> FigureBuilders:
    """The drive's figures, each built when saved; sensorless with a PI or MMRAS case, the
    paper's Figs 8–12 first."""
    timing = scenario_timing(settings)
    frames = {case: result.frame for case, result in results.items()}
    first = next(iter(frames.values()))
    figures = FigureBuilders({})
    if settings.control.sensorless and {PI_CASE, MMRAS_CASE} & set(frames):
        figures = paper_figures(frames, inertia=settings.motor.inertia,
                                damping=settings.motor.damping, pi_label=pi_label(settings))
    return figures | FigureBuilders({
        "speed": lambda: speed_figure(frames),
        "torque": lambda: torque_figure(first),
        "phase_currents": lambda: currents_figure(first),
        "back_emf": lambda: backemf_figure(first),
        "commutation": lambda: commutation_figure(first, timing),
    })


def pi_label(settings: Settings) -> str:
    """Which PI a figure shows: the paper's Fig. 12 PI overshoots, i.e. has no anti-windup."""
    return f"PI (anti-windup {'on' if settings.control.anti_windup else 'off'})"


CAPTIONS = {
    "fig08_emf_q": "Fig. 8: back-EMF e_q, real and estimated",
    "fig09_emf_d": "Fig. 9: back-EMF e_d, real and estimated",
    "fig10_parameters": "Fig. 10: identified damping and inertia",
    "fig11_torque": "Fig. 11: estimated load torque and electromagnetic torque",
    "fig12_speed": "Fig. 12: rotor speed with PI and with MMRAS, real and estimated",
    "zoom_load_step": "Zoom on the load step",
    "zoom_startup": "Zoom on the start-up",
    "observer_error": "Observer errors",
}


def _caption(stem: str) -> str:
    return CAPTIONS.get(stem, stem.replace("_", " ").capitalize())
