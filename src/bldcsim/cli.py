"""Command line: ``bldcsim run [SCENARIO] [--out DIR] [--set key=value …] [--controller pi,mmras]``,
``bldcsim motor [SCENARIO] [--out DIR] [--points N] [--max-torque NM]``
(:mod:`bldcsim.characteristic`), ``bldcsim replay CAPTURE --scenario PRESET [--out DIR]``
(:mod:`bldcsim.bench.replay`), ``bldcsim fmu [SCENARIO] --out FILE.fmu [--plant-only
[--plant-inputs duties]]`` (:mod:`bldcsim.fmu`), ``bldcsim tune …``, ``bldcsim sweep …`` and
``bldcsim robustness …`` (see :mod:`bldcsim.tuning.commands`); ``bldcsim --parts MODULE …``
imports a module of the user's that registers parts first.

Exit code 0 when every case's verdict is ok, 2 on bad input with one line on stderr that names
the setting and what is wrong, 1 when a case's verdict is not ok (one line on stderr per such
case, with its reason; its results are written all the same).
"""

import argparse
import importlib
import importlib.metadata
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path

from bldcsim.config import ConfigError, SettingsWarning
from bldcsim.scenarios import load_config, parse_set_options
from bldcsim.tuning.commands import add_batch_commands

EXIT_BAD_INPUT = 2
EXIT_FAILED_RUN = 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bldcsim", description="Simulate position-sensorless brushless DC motor drives.",
        epilog="Exit codes: 0 every case ok, 1 a case's verdict not ok, 2 bad input.")
    parser.add_argument("--version", action="version",
                        version=f"bldcsim {importlib.metadata.version('bldcsim')}")
    parser.add_argument("--parts", action="append", default=[], metavar="MODULE",
                        help="import MODULE first, a module of your own that registers parts "
                        "(the working folder is searched too); may be given again")
    commands = parser.add_subparsers(dest="command", required=True)
    run = commands.add_parser("run", help="simulate a scenario and write its run folder")
    _scenario_arguments(run, "runs/<scenario>-<timestamp>")
    run.add_argument("--controller", default=None,
                     help="speed controller(s) pi, mmras or pi,mmras (default: the scenario's "
                     "cases, else its control.speed_controller)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(handler=_run)
    motor = commands.add_parser(
        "motor", help="simulate the motor's characteristic at its nominal voltage beside the "
        "datasheet's ideal line")
    _scenario_arguments(motor, "runs/<scenario>-motor-<timestamp>")
    motor.add_argument("--points", type=int, default=8, help="load points (default: 8)")
    motor.add_argument("--max-torque", type=float, default=None, metavar="NM",
                       help="largest load torque [N*m] (default: half the ideal stall torque)")
    motor.set_defaults(handler=_motor)
    replay = commands.add_parser(
        "replay", help="run a throttle drive under a bench capture's commands and compare")
    replay.add_argument("capture", type=Path,
                        help="AM32 jsonl (cmd and status rows) or CSV (t, throttle, rpm, "
                        "optionally v_bus, i_bus); .gz accepted")
    replay.add_argument("--scenario", required=True,
                        help="preset name or TOML file of a throttle drive "
                        "(control.speed_controller = 'throttle')")
    replay.add_argument("--out", type=Path, default=None,
                        help="output folder (default: runs/<scenario>-replay-<timestamp>)")
    replay.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a setting by its dotted path")
    replay.set_defaults(handler=_replay)
    fmu = commands.add_parser(
        "fmu", help="write the scenario's drive, or its plant alone, as an FMI 2 "
        "co-simulation FMU")
    fmu.add_argument("scenario", nargs="?", default="paper",
                     help="preset name (default: paper) or path to a TOML file")
    fmu.add_argument("--out", type=Path, required=True, metavar="FILE.fmu",
                     help="the FMU file to write (an existing one is replaced)")
    fmu.add_argument("--plant-only", action="store_true",
                     help="the plant alone: gate signals (or leg duties) and load torque in, "
                     "currents, terminal voltages, speed, angle and torque out")
    fmu.add_argument("--plant-inputs", choices=("gates", "duties"), default="gates",
                     help="what drives the plant FMU's legs: the six gate signals (default) or "
                     "three leg duties, each communication step a centre-aligned PWM period")
    fmu.add_argument("--set", dest="overrides", action="append", default=[],
                     metavar="KEY=VALUE", help="override a setting by its dotted path")
    fmu.set_defaults(handler=_fmu)
    add_batch_commands(commands)
    return parser


def _scenario_arguments(command: argparse.ArgumentParser, default_out: str) -> None:
    """The scenario, ``--out`` and ``--set`` arguments of a command that runs one scenario."""
    command.add_argument("scenario", nargs="?", default="paper",
                         help="preset name (default: paper) or path to a TOML file")
    command.add_argument("--out", type=Path, default=None,
                         help=f"output folder (default: {default_out})")
    command.add_argument("--set", dest="overrides", action="append", default=[],
                         metavar="KEY=VALUE", help="override a setting by its dotted path")


def _run(args: argparse.Namespace) -> int:
    from bldcsim.build import check_buildable
    from bldcsim.control.parts import names
    from bldcsim.run_folder import (
        default_folder,
        prepare_folder,
        run_cases,
        with_controller,
        write_run,
    )

    settings = load_config(args.scenario, parse_set_options(args.overrides))
    check_buildable(settings)
    controllers = (args.controller.split(",") if args.controller
                   else list(settings.cases) or [settings.control.speed_controller])
    controllers = [name.strip() for name in controllers if name.strip()]
    if not controllers:
        raise ConfigError("--controller: name at least one speed controller")
    known = names("speed_law")
    for controller in controllers:
        if controller not in known:
            raise ConfigError(f"--controller: unknown speed law {controller!r} (known: "
                              f"{', '.join(known)})")
    for controller in controllers:
        check_buildable(with_controller(settings, controller))
    folder = prepare_folder(args.out or default_folder(settings))
    results = run_cases(settings, controllers, show_progress=not args.quiet)
    written = write_run(settings, results, folder)
    failed = [case for case, result in results.items() if result.status != "ok"]
    for case, result in results.items():
        m = result.metrics
        print(f"{case}: {result.status}, final speed {m['final_speed_rpm']:.1f} rpm, overshoot "
              f"{m['overshoot_pct']:.2f} %, torque ripple {m['torque_ripple_pp_nm']:.2f} N·m "
              f"({m['simulated_time_s']:.2f} s simulated in {m['wall_time_s']:.2f} s)")
    print(f"report: {written.report}")
    for case in failed:
        print(f"bldcsim: case '{case}' {results[case].status}: {results[case].reason}",
              file=sys.stderr)
    return EXIT_FAILED_RUN if failed else 0


def _motor(args: argparse.Namespace) -> int:
    import time

    from bldcsim.characteristic import write_characteristic
    from bldcsim.run_folder import prepare_folder

    settings = load_config(args.scenario, parse_set_options(args.overrides))
    folder = prepare_folder(args.out or Path("runs") / (
        f"{settings.name}-motor-{time.strftime('%Y%m%d-%H%M%S')}"))
    _, summary = write_characteristic(settings, folder, args.points, args.max_torque)
    print(summary)
    print(f"characteristic: {folder / 'characteristic.csv'}")
    return 0


def _replay(args: argparse.Namespace) -> int:
    import time

    from bldcsim.bench.capture import read_capture
    from bldcsim.bench.replay import replay_settings, run_replay
    from bldcsim.bench.replay_outputs import replay_table, write_replay
    from bldcsim.build import check_buildable
    from bldcsim.run_folder import prepare_folder

    capture = read_capture(args.capture)
    settings = load_config(args.scenario, parse_set_options(args.overrides))
    check_buildable(replay_settings(settings, capture))
    folder = prepare_folder(args.out or Path("runs") / (
        f"{settings.name}-replay-{time.strftime('%Y%m%d-%H%M%S')}"))
    replay = run_replay(settings, capture)
    path = write_replay(replay, folder)
    print(replay_table(replay.summary))
    print(f"replay: {path}")
    return 0


def _fmu(args: argparse.Namespace) -> int:
    from bldcsim.fmu import export_fmu

    settings = load_config(args.scenario, parse_set_options(args.overrides))
    path = export_fmu(settings, args.out, plant_only=args.plant_only,
                      plant_inputs=args.plant_inputs)
    print(f"fmu: {path}")
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A settings warning as one line, ``bldcsim: warning: …``; others as Python shows them."""
    if issubclass(category, SettingsWarning):
        print(f"bldcsim: warning: {message}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


_python_show_warning = warnings.showwarning


class _NoticeLines(logging.Handler):
    """bldcsim's notices (the ``bldcsim`` logger, INFO and above) as ``bldcsim: …`` lines on
    the standard error stream of the moment."""

    def emit(self, record: logging.LogRecord) -> None:
        print(f"bldcsim: {record.getMessage()}", file=sys.stderr, flush=True)


def _show_notices() -> None:
    log = logging.getLogger("bldcsim")
    if not any(isinstance(handler, _NoticeLines) for handler in log.handlers):
        log.addHandler(_NoticeLines(logging.INFO))
        log.setLevel(logging.INFO)


def _import_parts(modules: Sequence[str]) -> None:
    """Import the user's modules that register parts (``--parts``), from the working folder
    too.

    Raises
    ------
    ConfigError
        Naming the module, if it cannot be imported or registers a part that is refused.
    """
    if modules and os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())
    for name in modules:
        try:
            importlib.import_module(name)
        except ImportError as error:
            raise ConfigError(f"--parts {name}: cannot import it ({error})") from None
        except ValueError as error:  # a part the registry refuses
            raise ConfigError(f"--parts {name}: {error}") from None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``bldcsim`` command."""
    args = _parser().parse_args(argv)
    warnings.showwarning = _show_warning
    _show_notices()
    try:
        _import_parts(args.parts)
        return args.handler(args)
    except ConfigError as error:
        print(f"bldcsim: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ArithmeticError as error:  # e.g. a division by a vanishing setting in the loop
        print(f"bldcsim: error: the simulation failed numerically ({type(error).__name__}: "
              f"{error}); check settings of extreme size", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
