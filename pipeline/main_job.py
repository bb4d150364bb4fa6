"""``agv-main``: the whole product end to end, resumable.

    agv-main [--run main] [--campaign-trials 10] [--sweep-trials 2500] [--redo]

Steps (each one's outputs are kept; a re-run skips a step whose inputs and options are
unchanged, ``--redo`` redoes everything):

  campaign  ROS docking campaign through the nodes, on a private roscore  -> bags/runs/RUN/campaign
  sweep     headless sweep of both wall types (light bags, 2 processes)    -> bags/runs/RUN/sweep
  datasets  agv-dataset build / import-legacy                              -> runs/RUN/data/*
  model     agv-model train on the sweep                                   -> runs/RUN/model
  reports   noise floor; agv-model evaluate on the sweep's test split, the ROS campaign and
            the legacy rides; reports/RUN/report.md indexes everything      -> reports/RUN

Every process started is stopped, also on Ctrl-C (exit status 130, finished steps kept).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

from dataset.errors import DatasetError
from model.config import TrainerConfig
from model.errors import ModelError
from model.noise_floor import NoiseFloorConfig
from nodes.common.cli import OneLineParser, positive, run_name, seed
from nodes.common.errors import DockingError
from nodes.common.outputs import write_text
from nodes.common.provenance import REPO, git_commit

STEPS = ("campaign", "sweep", "datasets", "model", "reports")


@dataclass(frozen=True)
class JobConfig:
    run: str = "main"
    root: Path = REPO  # where bags/runs, runs/ and reports/ go
    campaign_trials: int = 10  # per wall type, through the ROS nodes
    campaign_rtf: float = 20.0  # an upper bound: lockstep runs as fast as the nodes go
    sweep_trials: int = 2500  # per wall type, headless
    seed: int = 0
    record_hz: float = 5.0
    jobs: int = 2
    epochs: int = TrainerConfig().max_epochs
    floor_conditions: int = NoiseFloorConfig().conditions
    floor_repeats: int = NoiseFloorConfig().repeats
    legacy: Optional[Path] = REPO.parent / "shared" / "data" / "legacy-robot"
    redo: bool = False

    def __post_init__(self) -> None:
        # outputs are named by the run: a name with a separator or "." / ".." would put (and
        # replace) them outside root/bags/runs, root/runs and root/reports
        try:
            run_name(self.run)
        except argparse.ArgumentTypeError as err:
            raise ValueError(f"run: {err}") from err

    @property
    def bags(self) -> Path:
        return self.root / "bags" / "runs" / self.run

    @property
    def work(self) -> Path:
        return self.root / "runs" / self.run

    @property
    def reports(self) -> Path:
        return self.root / "reports" / self.run


def say(text: str) -> None:
    print(f"main: {text}", file=sys.stderr, flush=True)


class State:
    """runs/RUN/state.json: each finished step with the options it ran with."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.done: Dict[str, Any] = json.loads(path.read_text()) if path.is_file() else {}

    def fresh(self, step: str, options: Dict[str, Any]) -> bool:
        return bool(self.done.get(step, {}).get("options") == options)

    def finish(self, step: str, options: Dict[str, Any], seconds: float, **facts: Any) -> None:
        self.done[step] = {"options": options, "seconds": round(seconds, 1), **facts}
        write_text(self.path, json.dumps(self.done, indent=2, default=str) + "\n")

    def forget_from(self, step: str) -> None:
        """A redone step makes every later step stale."""
        for later in STEPS[STEPS.index(step) :]:
            self.done.pop(later, None)


def run_campaign(config: JobConfig) -> Dict[str, Any]:
    """Both wall types through sim_node, wheel_controller_node, docking_node, trial_runner."""
    from pipeline.launcher import RosMaster

    out = config.bags / "campaign"
    home = config.work / "ros_home"
    home.mkdir(parents=True, exist_ok=True)
    total = 2 * config.campaign_trials
    master = RosMaster(home)
    try:
        argv = [
            "roslaunch",
            "agv_docking",
            "campaign.launch",
            f"out_dir:={out}",
            f"trials:={config.campaign_trials}",
            "wall:=both",
            f"seed:={config.seed}",
            f"real_time_factor:={config.campaign_rtf:g}",
        ]
        launch = master.start(argv, home / "campaign.log")
        shown = -1
        while launch.poll() is None:
            done = len(list(out.glob("*.bag"))) if out.is_dir() else 0
            if done != shown:
                say(f"campaign: {done}/{total} trials recorded")
                shown = done
            time.sleep(1.0)
        if launch.returncode != 0 or not (out / "summary.json").is_file():
            tail = (home / "campaign.log").read_text()[-2000:]
            raise RuntimeError(f"the ROS campaign failed (exit {launch.returncode}):\n{tail}")
    finally:
        master.close()
    summary = json.loads((out / "summary.json").read_text())
    say(f"campaign: {summary['docked']}/{summary['trials']} docked")
    return {"docked": summary["docked"], "trials": summary["trials"]}


def run_sweep(config: JobConfig) -> Dict[str, Any]:
    from nodes.common.progress import ProgressBar
    from nodes.simrun.job import SweepJob, run_job

    out = config.bags / "sweep"
    shutil.rmtree(out, ignore_errors=True)
    job = SweepJob(
        trials=config.sweep_trials,
        seed=config.seed,
        out=out,
        record_hz=config.record_hz,
        scan=False,
        jobs=config.jobs,
    )
    say(f"sweep: {job.trials} trials per wall type, seed {job.seed}, into {out}")
    summary = run_job(job, ProgressBar(label="main: sweep"))
    say(f"sweep: {summary['docked']}/{summary['trials']} docked in {summary['wall_seconds']:.0f} s")
    return {"docked": summary["docked"], "trials": summary["trials"]}


def run_datasets(config: JobConfig) -> Dict[str, Any]:
    from dataset.build import BuildConfig, build
    from nodes.common.progress import ProgressBar

    data = config.work / "data"
    sources = {
        "sweep": ("bags", config.bags / "sweep"),
        "campaign": ("bags", config.bags / "campaign"),
    }
    if config.legacy is not None and config.legacy.is_dir():
        sources["legacy"] = ("legacy", config.legacy)
    else:
        say(f"datasets: no legacy robot data at {config.legacy}; skipping its import")
        shutil.rmtree(data / "legacy", ignore_errors=True)
    made = {}
    for name, (kind, source) in sources.items():
        say(f"datasets: {name}: {kind} from {source}")
        manifest = build(
            BuildConfig(
                sources=(source,),
                out=data / name,
                kind=kind,
                jobs=config.jobs,
                force=True,
                command=("agv-main", "datasets", name),
            ),
            progress=ProgressBar(unit="sources", label=f"main: datasets: {name}"),
            warn=lambda line: say(f"datasets: {line}"),
        )
        made[name] = manifest["trials"]
    return {"trials": made}


def run_model(config: JobConfig) -> Dict[str, Any]:
    from model.config import TrainConfig
    from model.fit import fit_model

    train = TrainConfig.of(max_epochs=config.epochs, seed=config.seed)
    say(f"model: training on {config.work / 'data' / 'sweep'}")
    meta = fit_model(
        config.work / "data" / "sweep",
        config.work / "model",
        train,
        command=("agv-main", "model"),
        force=True,
    )
    return {"train_seconds": meta["train_seconds"]}


def run_reports(config: JobConfig) -> Dict[str, Any]:
    from model.evaluate import EvalConfig, read_run_config, write_evaluation
    from model.noise_floor import NoiseFloorConfig, write_noise_floor
    from nodes.common.names import CONTROLLERS, WALL_TYPES
    from pipeline.report import write_index

    out = config.reports
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    floor = out / "noise_floor.json"
    floor_config = NoiseFloorConfig(config.floor_conditions, config.floor_repeats)
    say(
        f"reports: noise floor, {floor_config.conditions} conditions x {floor_config.repeats} seeds"
    )
    # under the config the sweep ran with (the campaign's is the same; evaluate checks it)
    run_config = read_run_config(config.work / "data" / "sweep")
    # both presets on the same conditions (the report sets them side by side)
    write_noise_floor(floor, WALL_TYPES, floor_config, CONTROLLERS, config=run_config)
    model = config.work / "model"
    titles = {
        "sweep": "Headless sweep, test split",
        "campaign": "ROS campaign (trained on headless data: do the drivers agree?)",
        "legacy": "Legacy robot rides (real data; simulator not calibrated to it)",
    }
    for name, title in titles.items():
        data = config.work / "data" / name
        if not data.is_dir():
            continue
        say(f"reports: evaluating {model} on {data}")
        write_evaluation(
            EvalConfig(
                model,
                data,
                out / name,
                noise_floor=None if name == "legacy" else floor,
                floor=floor_config,
                title=title,
            ),
            force=True,
            log=lambda line: say(f"reports: {line}"),
        )
    index = write_index(config, out)
    return {"report": str(index)}


RUNNERS: Dict[str, Callable[[JobConfig], Dict[str, Any]]] = {
    "campaign": run_campaign,
    "sweep": run_sweep,
    "datasets": run_datasets,
    "model": run_model,
    "reports": run_reports,
}


def step_options(config: JobConfig, step: str) -> Dict[str, Any]:
    """The options a step's outputs depend on (a change redoes it and every later step)."""
    keys = {
        "campaign": ("campaign_trials", "campaign_rtf", "seed"),
        "sweep": ("sweep_trials", "seed", "record_hz"),
        "datasets": ("legacy",),
        "model": ("epochs", "seed"),
        "reports": ("floor_conditions", "floor_repeats"),
    }[step]
    values = asdict(config)
    return {k: str(values[k]) for k in keys}


def run_job(config: JobConfig) -> Path:
    state = State(config.work / "state.json")
    if config.redo:
        state.forget_from(STEPS[0])
    start = time.perf_counter()
    for i, step in enumerate(STEPS, start=1):
        options = step_options(config, step)
        if state.fresh(step, options):
            say(f"[{i}/{len(STEPS)}] {step}: done before, reusing (--redo to redo)")
            continue
        state.forget_from(step)
        say(f"[{i}/{len(STEPS)}] {step}")
        began = time.perf_counter()
        facts = RUNNERS[step](config)
        state.finish(step, options, time.perf_counter() - began, **facts)
        say(f"[{i}/{len(STEPS)}] {step}: finished in {time.perf_counter() - began:.0f} s")
    say(f"all steps done in {time.perf_counter() - start:.0f} s (commit {git_commit()})")
    return config.reports / "report.md"


def build_parser() -> argparse.ArgumentParser:
    d = JobConfig()
    parser = OneLineParser(prog="agv-main", description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--run", type=run_name, default=d.run, help=f"run name, a plain name (default {d.run})"
    )
    parser.add_argument("--root", type=Path, default=d.root, help="output root (default: repo)")
    parser.add_argument(
        "--campaign-trials",
        type=positive,
        default=d.campaign_trials,
        help=f"ROS trials per wall type (default {d.campaign_trials})",
    )
    parser.add_argument(
        "--sweep-trials",
        type=positive,
        default=d.sweep_trials,
        help=f"headless trials per wall type (default {d.sweep_trials})",
    )
    parser.add_argument("--seed", type=seed, default=d.seed, help="campaign/sweep/model seed")
    parser.add_argument("--epochs", type=positive, default=d.epochs, help="max training epochs")
    parser.add_argument("--floor-conditions", type=positive, default=d.floor_conditions)
    parser.add_argument("--floor-repeats", type=positive, default=d.floor_repeats)
    parser.add_argument("--jobs", type=positive, default=d.jobs, help="processes (default 2)")
    parser.add_argument(
        "--legacy",
        type=Path,
        default=d.legacy,
        help="legacy robot data folder (skipped when absent)",
    )
    parser.add_argument("--redo", action="store_true", help="redo every step")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    config = JobConfig(
        run=args.run,
        root=args.root.resolve(),
        campaign_trials=args.campaign_trials,
        sweep_trials=args.sweep_trials,
        seed=args.seed,
        epochs=args.epochs,
        floor_conditions=args.floor_conditions,
        floor_repeats=args.floor_repeats,
        jobs=args.jobs,
        legacy=args.legacy,
        redo=args.redo,
    )
    try:
        report = run_job(config)
    except KeyboardInterrupt:
        say(
            "interrupted: every process it started is stopped; finished steps are kept, "
            "run the same command to continue"
        )
        return 130
    except (RuntimeError, DockingError, DatasetError, ModelError, OSError) as err:
        say(f"error: {err} (finished steps are kept; the same command redoes the failed one)")
        return 1
    print(report)
    return 0


def entry() -> None:
    sys.exit(main())


if __name__ == "__main__":
    entry()
