"""The batch subcommands ``bldcsim tune``, ``bldcsim sweep``, ``bldcsim robustness`` and
``bldcsim compare``.

They run in local worker processes (``--workers``, default all cores) or on a dask.distributed
cluster (``--scheduler tcp://host:port``); all but ``compare`` save every finished case as it
completes and, with ``--resume``, continue an interrupted run from what it saved. Bad input is one
:class:`~bldcsim.config.ConfigError` line naming the option (exit code 2).
"""

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

from bldcsim.config import ConfigError, Settings
from bldcsim.scenarios import load_config, parse_set_options, settings_to_toml
from bldcsim.tuning.cases import (
    Case,
    grid,
    monte_carlo,
    parse_vary,
    read_cases,
    resolve_cases,
)
from bldcsim.tuning.evaluation import DEFAULT_DURATION_S, evaluation_overrides
from bldcsim.tuning.execution import open_executor, require_dask
from bldcsim.tuning.store import RECORDS_FOLDER, RecordStore

EXIT_INTERRUPTED = 130
DEFAULT_EMF_LIMIT_PCT = 3.6
"""The knee is chosen among points within this EMF error, %: the paper's 4 % (Validation,
"The paper's figures") less a margin, as the loaded paper scenario reads about 1 % higher than the
short no-load evaluation."""


def add_batch_commands(commands: argparse._SubParsersAction) -> None:
    """Register ``tune``, ``sweep``, ``robustness`` and ``compare`` with the ``bldcsim``
    subcommand parsers."""
    tune = commands.add_parser(
        "tune", help="NSGA-II search of the sliding-mode observer gains",
        description="Search (observer.bandwidth, observer.damping, observer.boundary_layer) by "
        "NSGA-II for a low steady EMF error and a low sensitivity to current noise; write "
        "evaluations.parquet, pareto.csv, pareto.png and best.toml into --out.")
    _common(tune)
    tune.add_argument("--pop", default="40", help="population size (default: 40)")
    tune.add_argument("--gen", default="25", help="generations (default: 25)")
    tune.add_argument("--duration", default=str(DEFAULT_DURATION_S),
                      help="simulated time of each evaluation run, s (default: "
                      f"{DEFAULT_DURATION_S:g}; --set simulation.duration wins)")
    tune.add_argument("--noise", default="0.05",
                      help="current noise of the noise-sensitivity run, A rms (default: 0.05)")
    tune.add_argument("--emf-limit", default=str(DEFAULT_EMF_LIMIT_PCT),
                      help="choose the knee among front points with at most this EMF error, "
                      f"%% (default: {DEFAULT_EMF_LIMIT_PCT:g})")
    tune.set_defaults(handler=_tune)
    sweep = commands.add_parser(
        "sweep", help="many runs of a scenario: Monte Carlo, grid or a CSV of cases",
        description="Simulate a scenario over ranges of settings (--vary, Monte Carlo or "
        "--grid) or the cases of a CSV file (--cases); write results.parquet, summary.csv and "
        "figures into --out.")
    _common(sweep)
    sweep.add_argument("--vary", action="append", default=[], metavar="KEY=LO:HI",
                       help="vary a setting by its dotted path between LO and HI")
    sweep.add_argument("--n", default=None,
                       help="Monte Carlo: cases; --grid: values per varied setting")
    sweep.add_argument("--grid", action="store_true", help="all combinations of N values each")
    sweep.add_argument("--cases", type=Path, default=None, metavar="FILE.csv",
                       help="one case per row; columns are dotted settings")
    sweep.set_defaults(handler=_sweep)
    robustness = commands.add_parser(
        "robustness", help="a Monte Carlo study of the drive over the motor's tolerances",
        description="Draw the plant within its tolerances (the controller's model held at the "
        "nominal motor), run each draw forward and reverse, and write results.parquet, "
        "summary.csv, figures and report.html into --out.")
    _common(robustness)
    robustness.add_argument("--n", default="200", help="draws (default: 200)")
    robustness.add_argument("--tolerance", action="append", default=[],
                            metavar="KEY=±X%|KEY=xA:B|KEY=LO:HI",
                            help="vary a setting (replaces its default tolerance, or adds one)")
    robustness.add_argument("--directions", default="forward,reverse",
                            help="run each draw in these directions (default: forward,reverse)")
    robustness.set_defaults(handler=_robustness)
    compare = commands.add_parser(
        "compare", help="the sensorless methods run alike and scored alike",
        description="Run each method (the scenario with the method's settings) through the "
        "same starts, steady runs, load step, speed step, low-speed holds and robustness "
        "draws; write runs.csv, scorecard.csv and report.html into --out.")
    _batch(compare)
    compare.add_argument("--methods", default=None,
                         help="methods to compare, comma-separated (default: every one, "
                         "smo,smo_six_step,zero_crossing,integration with bldcsim's own "
                         "parts)")
    compare.add_argument("--start-angles", default="12",
                         help="rotor angles the starts are tried at (default: 12)")
    compare.add_argument("--robustness-n", default="40",
                         help="robustness draws per method (default: 40)")
    compare.add_argument("--seed", default="0", help="seed of the draws (default: 0)")
    compare.set_defaults(handler=_compare, resume=False)


def _batch(parser: argparse.ArgumentParser) -> None:
    """The scenario, ``--set``, where to run, ``--out`` and ``--quiet``."""
    parser.add_argument("scenario", nargs="?", default="paper",
                        help="preset name (default: paper) or path to a TOML file")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a setting by its dotted path")
    parser.add_argument("--workers", default=None,
                        help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="run on this dask.distributed scheduler (tcp://host:port)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: runs/<command>-<scenario>-<timestamp>)")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def _common(parser: argparse.ArgumentParser) -> None:
    """:func:`_batch`, ``--resume`` and ``--seed``."""
    _batch(parser)
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted run saved in --out")
    parser.add_argument("--seed", default="0", help="random seed (default: 0)")


def _tune(args: argparse.Namespace) -> int:
    from bldcsim.tuning.nsga import TuneOptions, tune
    from bldcsim.tuning.tune_outputs import write_tune_outputs

    _check_scheduler(args)
    options = TuneOptions(population=_integer(args.pop, "--pop", 2),
                          generations=_integer(args.gen, "--gen", 1),
                          seed=_integer(args.seed, "--seed", 0),
                          current_noise=_positive(args.noise, "--noise"))
    duration, emf_limit = _positive(args.duration, "--duration"), _positive(args.emf_limit,
                                                                            "--emf-limit")
    workers = _workers(args)
    settings = load_config(args.scenario, {**evaluation_overrides(duration),
                                           **parse_set_options(args.overrides)})
    folder = _folder(args, f"tune-{settings.name}")
    spec = {"command": "tune", "settings": settings_to_toml(settings), **vars(options)}
    try:
        with open_executor(workers, args.scheduler) as executor:
            store = RecordStore.open(folder, spec, args.resume)
            result = tune(settings, options, store, executor, show_progress=not args.quiet)
    except KeyboardInterrupt:
        return _interrupted(folder)
    outputs = write_tune_outputs(folder, [result.default, *result.evaluations], emf_limit,
                                 options.current_noise)
    total = len(result.evaluations) + 1
    print(f"tune: {total} evaluations ({result.simulated} simulated, "
          f"{total - result.simulated} read back), {len(outputs.front)} on the Pareto front")
    if outputs.chosen is not None:
        c = outputs.chosen
        print(f"chosen: observer.bandwidth={c['bandwidth']:.6g} observer.damping="
              f"{c['damping']:.6g} observer.boundary_layer={c['boundary_layer']:.6g} "
              f"(EMF error {c['emf_error_pct']:.3g} %, noise sensitivity "
              f"{c['noise_sensitivity_v']:.3g} V)")
    print(f"best: {folder / 'best.toml'}")
    return 0


def _run_saved_cases(args: argparse.Namespace, command: str, folder: Path, settings: Settings,
                     typed: list, workers: int):
    """Simulate every case not yet saved in ``folder``, on the local pool or the cluster;
    the :class:`~bldcsim.tuning.sweep.SweepResult`, or None after Ctrl-C."""
    from bldcsim.tuning.sweep import run_sweep

    spec = {"command": command, "settings": settings_to_toml(settings), "cases": typed}
    try:
        with open_executor(workers, args.scheduler) as executor:
            store = RecordStore.open(folder, spec, args.resume)
            return run_sweep(settings, typed, store, executor, show_progress=not args.quiet)
    except KeyboardInterrupt:
        return None


def _sweep(args: argparse.Namespace) -> int:
    from bldcsim.tuning.sweep_outputs import write_sweep_outputs

    _check_scheduler(args)
    keys, cases, describe = _sweep_cases(args)
    workers = _workers(args)
    settings, typed = resolve_cases(args.scenario, parse_set_options(args.overrides), cases,
                                    keys, describe)
    folder = _folder(args, f"sweep-{settings.name}")
    result = _run_saved_cases(args, "sweep", folder, settings, typed, workers)
    if result is None:
        return _interrupted(folder)
    results = write_sweep_outputs(folder, result.records, keys)
    ok = int((results["status"] == "ok").sum())
    failed = ", ".join(f"{count} {status}" for status, count
                       in results["status"].value_counts().items() if status != "ok")
    print(f"sweep: {len(results)} cases ({result.simulated} simulated, "
          f"{len(results) - result.simulated} read back), {ok} ok, {len(results) - ok} failed"
          + (f" ({failed})" if failed else ""))
    print(f"results: {folder / 'results.parquet'}")
    return 0


def _robustness(args: argparse.Namespace) -> int:
    from bldcsim.tuning.robustness import controller_pins, parse_directions, study_cases
    from bldcsim.tuning.robustness_outputs import results_frame, write_robustness_outputs
    from bldcsim.tuning.robustness_report import write_robustness_report
    from bldcsim.tuning.tolerances import draw, parse_tolerances

    _check_scheduler(args)
    n, seed = _integer(args.n, "--n", 1), _integer(args.seed, "--seed", 0)
    directions = parse_directions(args.directions)
    workers = _workers(args)
    overrides = parse_set_options(args.overrides)
    nominal = load_config(args.scenario, overrides)
    overrides |= controller_pins(nominal)
    tolerances = parse_tolerances(args.tolerance, nominal)
    draws = draw(tolerances, n, seed)
    cases = study_cases(nominal, draws, directions)
    keys = list(dict.fromkeys(key for case in cases for key in case.values))
    settings, typed = resolve_cases(args.scenario, overrides, [c.values for c in cases], keys,
                                    lambda k: f"--tolerance: draw {cases[k].draw} "
                                    f"({cases[k].direction})")
    folder = _folder(args, f"robustness-{settings.name}")
    result = _run_saved_cases(args, "robustness", folder, settings, typed, workers)
    if result is None:
        return _interrupted(folder)
    results = results_frame(result.records, cases, draws, tolerances)
    summary, figures = write_robustness_outputs(folder, results, tolerances)
    report = write_robustness_report(folder / "report.html", scenario=settings.name,
                                     settings_toml=settings_to_toml(settings), seed=seed,
                                     tolerances=tolerances, summary=summary, figures=figures)
    overall = summary.iloc[-1]
    print(f"robustness: {len(results)} runs ({result.simulated} simulated, "
          f"{len(results) - result.simulated} read back): verdict ok "
          f"{overall['verdict_ok_pct']:.1f} %, final speed within 1 % "
          f"{overall['speed_within_1pct_pct']:.1f} %, Ĵ within 10 % "
          f"{overall['inertia_within_10pct_pct']:.1f} %")
    print(f"report: {report}")
    return 0


def _compare(args: argparse.Namespace) -> int:
    import pandas as pd

    from bldcsim.progress import progress_bar
    from bldcsim.run_folder import prepare_folder
    from bldcsim.tuning.compare import (
        CompareTask,
        compare_cases,
        method_overrides,
        methods,
        run_compare_case,
        scorecard,
    )
    from bldcsim.tuning.compare_outputs import write_compare_outputs

    _check_scheduler(args)
    settings = load_config(args.scenario, parse_set_options(args.overrides))
    chosen = [m.strip() for m in args.methods.split(",") if m.strip()] \
        if args.methods is not None else list(methods())
    if not chosen:
        raise ConfigError("--methods: name at least one method")
    for method in chosen:
        method_overrides(settings, method)  # (refuses an unknown one)
    workers = _workers(args)
    cases = compare_cases(settings, chosen, _integer(args.start_angles, "--start-angles", 1),
                          _integer(args.robustness_n, "--robustness-n", 0),
                          _integer(args.seed, "--seed", 0))
    folder = prepare_folder(_folder(args, f"compare-{settings.name}"))
    records: list[dict | None] = [None] * len(cases)
    with open_executor(workers, args.scheduler) as executor, progress_bar(
            total=len(cases), desc="compare", unit="run", disable=args.quiet) as bar:
        for k, record in executor.run(run_compare_case,
                                      [CompareTask(settings, case) for case in cases]):
            records[k] = record
            bar.update(1)
    runs = pd.DataFrame(records)
    card = scorecard(runs, chosen)
    report = write_compare_outputs(folder, runs, card, scenario=settings.name,
                                   settings_toml=settings_to_toml(settings))
    for row in card.to_dict("records"):
        print(f"{row['method']}: starts {row['starts_ok']}/{row['starts']}, load step "
              f"{row['load_step_status']}, speed step {row['speed_step_status']}, commutation "
              f"error at rated {row['commutation_rms_deg_100%']:.2f} deg RMS, lowest speed "
              f"{row['lowest_speed_pct_unloaded']:g} / {row['lowest_speed_pct_loaded']:g} % "
              f"(unloaded / loaded), robustness {row['robustness_pass_pct']:.0f} %")
    print(f"report: {report}")
    return 0


def _sweep_cases(args: argparse.Namespace
                 ) -> tuple[list[str], list[Case], Callable[[int], str]]:
    """The varied settings, the cases and how to name case ``k`` in an error."""
    seed = _integer(args.seed, "--seed", 0)
    ranges = parse_vary(args.vary)
    if ranges and args.cases is not None:
        raise ConfigError("--cases: give either --vary or --cases, not both")
    if ranges:
        if args.n is None:
            raise ConfigError("--n: --vary needs the number of cases (or grid values) --n N")
        n = _integer(args.n, "--n", 1)
        cases = grid(ranges, n) if args.grid else monte_carlo(ranges, n, seed)
        return [r.key for r in ranges], cases, lambda k: f"--vary: case {k}"
    if args.cases is None:
        raise ConfigError("--vary: give --vary KEY=LO:HI (with --n N) or --cases FILE.csv")
    if args.n is not None or args.grid:
        raise ConfigError("--n: --n and --grid go with --vary, not with --cases")
    keys, cases = read_cases(args.cases)
    return keys, cases, lambda k: f"--cases {str(args.cases)!r}: row {k + 2}"


def _folder(args: argparse.Namespace, name: str) -> Path:
    if args.out is not None:
        return args.out
    if args.resume:
        raise ConfigError("--resume: name the folder of the run to continue with --out")
    return Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"


def _check_scheduler(args: argparse.Namespace) -> None:
    """Before any other check: ``--scheduler`` needs the dask extra installed."""
    if args.scheduler is not None:
        require_dask(args.scheduler)


def _workers(args: argparse.Namespace) -> int | None:
    if args.workers is None:
        return None
    if args.scheduler is not None:
        raise ConfigError("--workers: not with --scheduler (the cluster has its own workers)")
    return _integer(args.workers, "--workers", 1)


def _interrupted(folder: Path) -> int:
    saved = len(list((folder / RECORDS_FOLDER).glob("*.json")))
    print(f"bldcsim: interrupted; {saved} finished cases are saved in '{folder}', "
          "--resume continues", file=sys.stderr)
    return EXIT_INTERRUPTED


def _integer(text: str, option: str, minimum: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise ConfigError(f"{option}: must be a whole number (got {text!r})") from None
    if value < minimum:
        raise ConfigError(f"{option}: must be >= {minimum} (got {value})")
    return value


def _positive(text: str, option: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f"{option}: must be a number (got {text!r})") from None
    if not value > 0.0 or value == float("inf"):
        raise ConfigError(f"{option}: must be a finite number > 0 (got {text!r})")
    return value
