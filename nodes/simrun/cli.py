"""``agv-sim``: headless, batched docking sweeps.

    agv-sim run --wall both --trials 1000 --seed 1 [--controller legacy] [--json]
    agv-sim run --trials 2500 --out bags/runs/sweep --record-hz 10 --no-scan --jobs 2

Prints a short table, or one JSON object with ``--json``; progress goes to stderr (``--quiet``
turns it off).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import List, Optional

from nodes.common.cli import OneLineParser, count, positive
from nodes.common.errors import DockingError
from nodes.common.names import CONTROLLERS, SENSOR_KINDS, WALL_CHOICES
from nodes.common.progress import ProgressBar
from nodes.sim.settings import load_config
from nodes.sim.summary import format_table, summarise
from nodes.simrun.sweep import RecordOptions, run_sweep, sample_sweep, walls_for


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="agv-sim", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    run = sub.add_parser("run", help="run a headless docking sweep and print its summary")
    run.add_argument(
        "--wall",
        choices=WALL_CHOICES,
        default="both",
        help="wall type; 'both' runs --trials of each (default: both)",
    )
    run.add_argument(
        "--trials", type=count, default=200, help="trials per wall type (default: 200)"
    )
    run.add_argument("--seed", type=int, default=0, help="campaign seed (default: 0)")
    run.add_argument("--config", type=Path, help="YAML overrides of config/agv.yaml")
    run.add_argument(
        "--controller",
        choices=CONTROLLERS,
        default="default",
        help="docking controller preset (default: default)",
    )
    run.add_argument(
        "--sensor",
        choices=SENSOR_KINDS,
        default="pololu",
        help="range sensors the controller uses (default: pololu ToF)",
    )
    run.add_argument(
        "--batch", type=positive, default=1000, help="trials simulated in lockstep (default: 1000)"
    )
    run.add_argument(
        "--no-noise", action="store_true", help="switch off every sensor and encoder error"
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
        "--jobs", type=positive, default=1, help="with --out: processes writing bags (default: 1)"
    )
    return parser


def record_options(args: argparse.Namespace, control_rate_hz: float) -> RecordOptions:
    """--record-hz / --no-scan / --jobs as RecordOptions (the rate must divide the control rate)."""
    every = 1
    if args.record_hz is not None:
        ratio = control_rate_hz / args.record_hz if args.record_hz > 0 else 0.0
        every = int(round(ratio))
        if every < 1 or abs(ratio - every) > 1e-6:
            raise DockingError(
                f"--record-hz {args.record_hz:g}: must divide the control rate "
                f"{control_rate_hz:g} Hz (e.g. {control_rate_hz / 5:g})"
            )
    return RecordOptions(every=every, scan=not args.no_scan, jobs=args.jobs)


def _prepare_out(out: Optional[Path], force: bool) -> None:
    if out is None:
        return
    if out.exists() and not out.is_dir():
        raise DockingError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(out.glob("*.bag")) and not force:
        raise DockingError(f"--out {out}: already holds bags (use a new folder or --force)")
    out.mkdir(parents=True, exist_ok=True)


def run_command(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    sets = sample_sweep(config, walls_for(args.wall), args.trials, args.seed)
    _prepare_out(args.out, args.force)
    progress = None if args.quiet else ProgressBar()
    results, seconds = run_sweep(
        config,
        sets,
        args.controller,
        args.sensor,
        args.batch,
        noise=not args.no_noise,
        progress=progress,
        out_dir=args.out,
        metadata={"campaign_seed": args.seed},
        recording=record_options(args, config.sim.control_rate_hz),
    )
    summary = summarise(results, seconds)
    summary.update(controller=args.controller, sensor=args.sensor, seed=args.seed)
    if args.out is not None:
        summary["out"] = str(args.out)
        (args.out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_table(summary))
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return run_command(args)
    except (DockingError, ValueError) as err:
        print(f"agv-sim: error: {err}", file=sys.stderr)
        return 2


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
