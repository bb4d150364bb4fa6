"""``agv-sim``: headless, batched docking sweeps.

    agv-sim run --wall both --trials 1000 --seed 1 [--controller legacy] [--json]
    agv-sim run --trials 2500 --out bags/runs/sweep --record-hz 10 --no-scan --jobs 2
    agv-sim compare ../shared/data/legacy-robot/rides_500_2 --repeats 20 [--config ROBOT.yaml]
    agv-sim calibrate ../shared/data/legacy-robot/rides_500_2 -o config/robots/vc200.yaml --jobs 2
    agv-sim identify ../shared/data/legacy-robot/rides_500_2 -o my-robot.yaml
    agv-sim tune my-robot.yaml -o my-robot-tuned.yaml

Prints a short table, or one JSON object with ``--json``; progress goes to stderr (``--quiet``
turns it off).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, List, Optional, Tuple

from nodes.common.cli import OneLineParser, count, guarded, positive, seed
from nodes.common.errors import DockingError
from nodes.common.names import CONTROLLERS, SOURCES, WALL_CHOICES
from nodes.common.progress import ProgressBar
from nodes.sim.faults import FAULT_NAMES
from nodes.sim.settings import load_config, with_faults, world_config
from nodes.sim.summary import format_table
from nodes.sim.world import WORLDS
from nodes.simrun.job import SweepJob, run_job


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="agv-sim", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    run = sub.add_parser("run", help="run a headless docking sweep and print its summary")
    d = SweepJob()
    run.add_argument(
        "--wall",
        choices=WALL_CHOICES,
        help=f"wall type; 'both' runs --trials of each (default: {d.wall})",
    )
    run.add_argument(
        "--trials",
        type=positive,
        help=f"trials per wall type, >= 1 (default: {d.trials})",
    )
    run.add_argument(
        "--trials-file",
        type=Path,
        metavar="FILE",
        help="take each trial's start from a row of this CSV or Parquet table (a dataset's "
        "trials.parquet as it is: wall_type, distance_from_wall, rotation_angle, base_speed, "
        "distance_setpoint, front_setpoint, end_wall_ahead or initial_front_distance for L, "
        "trial); instead of --wall/--trials",
    )
    run.add_argument(
        "--repeats",
        type=positive,
        default=d.repeats,
        help=f"with --trials-file: noise seeds per row (default: {d.repeats}); --json then "
        "gives per_trial",
    )
    run.add_argument(
        "--seed", type=seed, default=d.seed, help=f"campaign seed, 0 to 2^63-1 (default: {d.seed})"
    )
    run.add_argument("--config", type=Path, help="YAML overrides of config/agv.yaml")
    run.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default=d.controller,
        help=f"docking controller preset (default: {d.controller})",
    )
    run.add_argument(
        "--sensor",
        choices=SOURCES,
        default=d.sensor,
        help="where the controller's readings come from: a range sensor kind, the laser "
        f"scanner's wall fits, or pololu and laser fused (README 'Sensor sources'; default: "
        f"{d.sensor})",
    )
    run.add_argument(
        "--world",
        choices=tuple(WORLDS),
        help="an imperfect world (README 'Worlds'): its fields replace those of sim.world in "
        "--config; default: the config's world (ideal walls)",
    )
    run.add_argument(
        "--batch",
        type=positive,
        default=d.batch,
        help=f"trials simulated in lockstep (default: {d.batch})",
    )
    run.add_argument(
        "--no-noise", action="store_true", help="switch off every sensor and encoder error"
    )
    run.add_argument(
        "--fault",
        action="append",
        choices=FAULT_NAMES,
        default=[],
        metavar="NAME",
        help="inject this fault into every trial (repeatable; onset and parameters from "
        "sim.faults in --config, else the defaults; README 'Faults'): " + ", ".join(FAULT_NAMES),
    )
    run.add_argument(
        "--max-retries",
        type=count,
        default=0,
        metavar="N",
        help="after a recoverable failure, or leaving the abort corridor, back off and "
        "approach again up to N times (README 'Retries'; default 0)",
    )
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    run.add_argument(
        "--out", type=Path, help="write one ROS 1 bag per trial into this folder (and summary.json)"
    )
    run.add_argument(
        "--force", action="store_true", help="allow --out to be a folder that already holds bags"
    )
    run.add_argument(
        "--record-hz",
        type=float,
        help="with --out: record the per-step topics at this rate and each sensor at most at it "
        "(default: every control step); lighter bags for large sweeps",
    )
    run.add_argument("--no-scan", action="store_true", help="with --out: leave /scan out")
    run.add_argument(
        "--jobs",
        type=positive,
        default=d.jobs,
        help=f"processes running the trials (and writing bags with --out; default: {d.jobs})",
    )
    _compare_parser(sub)
    _calibrate_parser(sub)
    _identify_parser(sub)
    _tune_parser(sub)
    return parser


def _rides_argument(parser: Any) -> None:
    parser.add_argument(
        "rides", nargs="+", type=Path, help="legacy ride logs (CSV) or folders of them"
    )


def _fitting_arguments(parser: Any) -> None:
    """What calibrate and identify share: the rides, the profile to write, where to start."""
    _rides_argument(parser)
    parser.add_argument(
        "-o", "--out", type=Path, required=True, help="the robot profile to write (YAML)"
    )
    parser.add_argument("--config", help="YAML overrides the fit starts from (default: built-in)")


def _score_repeats_argument(parser: Any) -> None:
    """What calibrate and identify's cross-validation share: the replays per held-out ride."""
    parser.add_argument(
        "--score-repeats",
        type=positive,
        default=20,
        help="noise seeds per held-out ride when a fold is scored (20)",
    )


def _identify_parser(sub: Any) -> None:
    ident = sub.add_parser(
        "identify",
        help="identify the motors from the wheel speeds real rides logged (least squares, "
        "open loop) and write a robot profile with our controller tuned for them",
    )
    _fitting_arguments(ident)
    ident.add_argument("--force", action="store_true", help="replace an existing profile")
    ident.add_argument(
        "--no-speed-noise",
        action="store_true",
        help="write no speed noise (the motors alone); default: the speed noise whose scatter "
        "turns the robot as far as the rides' wheels turn beyond the motors (README 'The "
        "wheels' scatter')",
    )
    ident.add_argument(
        "--folds",
        type=count,
        default=0,
        help="first cross-validate by ride with this many folds, as calibrate does (each "
        "fold's motors identified from its training rides alone; default 0: none)",
    )
    _score_repeats_argument(ident)
    ident.add_argument("--seed", type=seed, default=0, help="seed of the folds and replays (0)")


def _tune_parser(sub: Any) -> None:
    tune = sub.add_parser(
        "tune",
        help="fit our default controller (wheel loops, stop coast, monitor) to a robot "
        "profile's motors and write the profile with those settings",
    )
    tune.add_argument("profile", type=Path, help="a robot profile (YAML with sim.robot motors)")
    tune.add_argument("-o", "--out", type=Path, required=True, help="the tuned profile to write")
    tune.add_argument(
        "--wheel-response",
        type=float,
        default=0.1,
        help="the wheel loops' wanted response time in seconds (lambda tuning; default: 0.1)",
    )
    tune.add_argument(
        "--force", action="store_true", help="replace an existing -o (PROFILE itself included)"
    )


def _calibrate_parser(sub: Any) -> None:
    cal = sub.add_parser(
        "calibrate",
        help="fit the simulator's motors to real rides (CMA-ES) and write a robot profile",
    )
    _fitting_arguments(cal)
    cal.add_argument("--folds", type=positive, default=4, help="cross-validation folds (4)")
    cal.add_argument("--generations", type=positive, default=12, help="CMA-ES generations (12)")
    cal.add_argument("--popsize", type=positive, default=8, help="CMA-ES population (8)")
    cal.add_argument(
        "--repeats", type=positive, default=4, help="noise seeds per ride in the fit (4)"
    )
    _score_repeats_argument(cal)
    cal.add_argument("--seed", type=seed, default=0, help="seed of folds, fit and noise (0)")
    cal.add_argument("--jobs", type=positive, default=1, help="processes evaluating candidates (1)")
    cal.add_argument("--force", action="store_true", help="replace an existing profile")
    cal.add_argument(
        "--tof-errors",
        choices=("scanner", "config"),
        default="scanner",
        help="the side ToF pair's range errors: measured against the laser scans of the rides "
        "that have them (scanner, default; none: the config's), or the config's (config)",
    )


def _compare_parser(sub: Any) -> None:
    cmp = sub.add_parser(
        "compare",
        help="replay real rides' starts in the simulator and score it against the rides "
        "(docking distance and time, final distance, overshoot, interval coverage)",
    )
    _rides_argument(cmp)
    cmp.add_argument("--config", help="YAML overrides of config/agv.yaml (a robot profile)")
    cmp.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="legacy",
        help="docking controller preset (default: legacy, what drove the legacy rides)",
    )
    cmp.add_argument(
        "--repeats", type=positive, default=20, help="noise seeds per ride (default: 20)"
    )
    cmp.add_argument("--seed", type=seed, default=0, help="seed of the repeats (default: 0)")
    cmp.add_argument(
        "--jobs", type=positive, default=1, help="processes running the trials (default: 1)"
    )
    cmp.add_argument("--json", action="store_true", help="print one JSON object")
    cmp.add_argument("--quiet", action="store_true", help="no progress on stderr")


def job_of(args: argparse.Namespace) -> SweepJob:
    """The command line as a SweepJob (flags merged into the one config object)."""
    d = SweepJob()
    if args.trials_file is not None and (args.wall is not None or args.trials is not None):
        raise DockingError("--trials-file: its rows are the trials (no --wall or --trials)")
    if args.trials_file is None and args.repeats != d.repeats:
        raise DockingError("--repeats: needs --trials-file")
    return SweepJob(
        config=with_faults(world_config(load_config(args.config), args.world), args.fault),
        wall=args.wall or d.wall,
        trials=args.trials or d.trials,
        trials_file=args.trials_file,
        repeats=args.repeats,
        seed=args.seed,
        controller=args.controller,
        sensor=args.sensor,
        batch=args.batch,
        noise=not args.no_noise,
        out=args.out,
        force=args.force,
        record_hz=args.record_hz,
        scan=not args.no_scan,
        jobs=args.jobs,
        max_retries=args.max_retries,
    )


def _rides_of(args: argparse.Namespace) -> Tuple[List[Any], List[str]]:
    """The usable rides of ``args.rides`` and why the others were skipped (said on stderr)."""
    from pipeline.rides import load_rides

    rides, skipped = load_rides(args.rides)
    for reason in skipped:
        print(f"agv-sim {args.command}: skipped {reason}", file=sys.stderr)
    return rides, skipped


def compare_command(args: argparse.Namespace) -> int:
    from pipeline.rides import compare, format_comparison

    rides, skipped = _rides_of(args)
    config = load_config(args.config)
    progress = None if args.quiet else ProgressBar()
    summary = compare(config, rides, args.repeats, args.seed, args.controller, args.jobs, progress)
    summary["skipped"] = skipped
    print(json.dumps(summary, indent=2) if args.json else format_comparison(summary))
    return 0


def calibrate_command(args: argparse.Namespace) -> int:
    from pipeline.calibrate import FitOptions, calibrate

    rides, skipped = _rides_of(args)
    options = FitOptions(args.generations, args.popsize, args.repeats, args.seed, args.jobs)
    report = calibrate(
        load_config(args.config),
        rides,
        args.out,
        options,
        args.folds,
        args.score_repeats,
        args.force,
        tof_errors=args.tof_errors,
    )
    cv = report["cross_validation"]
    print(f"wrote {args.out} and its report ({report['wall_s']:.0f} s)")
    brief = {k: v for k, v in cv.items() if k not in ("per_ride", "fits", "with_spread")}
    brief["with_spread"] = {k: v for k, v in cv["with_spread"].items() if k != "per_ride"}
    print(json.dumps(brief, indent=2))
    return 0


def identify_command(args: argparse.Namespace) -> int:
    from pipeline.calibrate import identify_profile

    rides, skipped = _rides_of(args)
    result = identify_profile(
        load_config(args.config),
        rides,
        args.out,
        args.force,
        speed_noise=not args.no_speed_noise,
        folds=args.folds,
        score_repeats=args.score_repeats,
        seed=args.seed,
    )
    print(f"wrote {args.out} ({result['wall_s']:.0f} s)")
    print(json.dumps(result, indent=2))
    return 0


def tune_command(args: argparse.Namespace) -> int:
    from pipeline.tune import tune_profile

    noted = tune_profile(args.profile, args.out, args.wheel_response, args.force)
    scatter = noted.scatter_rad
    print(f"wrote {args.out}")
    print(
        f"a stop scatters the heading by {scatter:.4f} rad (sd; the speed noise over its run-on): "
        + noted.verdict,
        file=sys.stderr,
    )
    print(json.dumps(noted.tuned, indent=2))
    return 0


def run_command(args: argparse.Namespace) -> int:
    if args.command == "compare":
        return compare_command(args)
    if args.command == "calibrate":
        return calibrate_command(args)
    if args.command == "identify":
        return identify_command(args)
    if args.command == "tune":
        return tune_command(args)
    summary = run_job(job_of(args), None if args.quiet else ProgressBar())
    print(json.dumps(summary, indent=2) if args.json else format_table(summary))
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    return guarded("agv-sim", lambda: run_command(args), (DockingError, ValueError))


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
