"""``agv-dataset``: build the docking dataset from trial bags and legacy ride logs, plot trials.

    agv-dataset build bags/runs/sweep bags/runs/campaign -o data/sweep --jobs 2
    agv-dataset import-legacy ../shared/data/legacy-robot -o data/legacy
    agv-dataset plot-trial bags/runs/sweep/straight_00000.bag -o straight.png

Skipped sources get one ``skipped PATH: reason`` line on stderr (and are listed in
dataset.json); a known error is one ``agv-dataset: error: ...`` line and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, List, Optional

from dataset import runconfig
from dataset.build import BuildConfig, build, read_source
from dataset.errors import DatasetError
from dataset.profiles import PROFILES
from nodes.common.cli import OneLineParser, guarded, positive
from nodes.common.outputs import refuse_existing, staged_file
from nodes.common.progress import ProgressBar


def _add_build_options(cmd: argparse.ArgumentParser) -> None:
    cmd.add_argument("-o", "--out", type=Path, required=True, help="dataset folder to write")
    cmd.add_argument(
        "--jobs", type=positive, default=1, help="processes reading sources (default 1)"
    )
    cmd.add_argument("--strict", action="store_true", help="fail on the first skipped source")
    cmd.add_argument("--force", action="store_true", help="replace an existing output folder")
    cmd.add_argument("--quiet", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="agv-dataset", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    cmd = sub.add_parser("build", help="trial bags -> trials.parquet, steps.parquet, dataset.json")
    cmd.add_argument("sources", nargs="+", type=Path, help="bags or folders of bags")
    cmd.add_argument(
        "--profile",
        choices=sorted(PROFILES),
        default="agv",
        help="topic mapping: agv (this project's bags, default) or legacy-vc200 (the legacy "
        "robot's recordings)",
    )
    _add_build_options(cmd)
    cmd = sub.add_parser("import-legacy", help="legacy ride CSV logs -> the same tables")
    cmd.add_argument("sources", nargs="+", type=Path, help="ride_*.csv files or folders of them")
    _add_build_options(cmd)
    cmd = sub.add_parser("plot-trial", help="docking-procedure figure of one trial")
    cmd.add_argument("source", type=Path, help="a trial bag or a legacy ride CSV")
    cmd.add_argument("-o", "--out", type=Path, required=True, help="PNG file to write")
    cmd.add_argument("--profile", choices=sorted(PROFILES), default="agv", help="for a bag")
    cmd.add_argument("--force", action="store_true", help="replace an existing PNG file")
    return parser


def _warn(line: str) -> None:
    print(line, file=sys.stderr)


def run_build(args: argparse.Namespace, kind: str, argv: List[str]) -> int:
    config = BuildConfig(
        sources=tuple(args.sources),
        out=args.out,
        kind=kind,
        profile=getattr(args, "profile", "agv"),
        jobs=args.jobs,
        strict=args.strict,
        force=args.force,
        command=("agv-dataset", *argv),
    )
    progress = None if args.quiet else ProgressBar("sources", label="reading")
    manifest = build(config, progress=progress, warn=_warn)
    counts = ", ".join(
        f"{wall} {sum(by.values())} ({', '.join(f'{k} {v}' for k, v in sorted(by.items()))})"
        for wall, by in sorted(manifest["counts"].items())
    )
    print(
        f"wrote {args.out}: {manifest['trials']} trials [{counts}], "
        f"{len(manifest['skipped'])} skipped"
    )
    return 0


def run_plot(args: argparse.Namespace) -> int:
    import pandas as pd

    from dataset.plots import plot_trial

    kind = "legacy" if args.source.suffix == ".csv" else "bags"
    refuse_existing(args.out, args.force)
    if not args.source.is_file():
        raise DatasetError(f"{args.source}: no such file")
    path, _, data, reason = read_source((str(args.source), kind, args.profile))
    if data is None:
        raise DatasetError(f"{path}: {reason}")
    steps: Any = pd.DataFrame({k: v for k, v in data.steps.items()})
    config = runconfig.config_of(data.config, f"{path} (its recorded config)")
    with staged_file(args.out) as tmp:
        plot_trial(data.trial.as_dict(), steps, tmp, config)
    print(f"wrote {args.out}")
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if args.command == "plot-trial":
        return guarded("agv-dataset", lambda: run_plot(args), (DatasetError,))
    kind = "legacy" if args.command == "import-legacy" else "bags"
    return guarded("agv-dataset", lambda: run_build(args, kind, argv), (DatasetError,))


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
