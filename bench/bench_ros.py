"""Benchmark of the ROS drivers (issue: ROS 1 nodes that run docking trials and write bags).

1. A campaign through all ROS nodes (own roscore on a free port, lockstep simulator, as fast as
   the nodes go): the real-time factor it reaches (sim seconds / wall seconds of the campaign).
2. The same trials headless: medians of docking distance and time, ROS / headless, and how
   far apart the single trials' docking distances are (the lockstep loop should reproduce
   each headless trial); with --unpinned-baseline the same campaign with the nodes left
   where the OS puts them, for the pinning's ratio.
3. The bag-writing rate of ``agv-sim run --out`` (trials/s and MB/s).

    .venv/bin/python bench/bench_ros.py [--trials 20] [--seed 0] [--bag-trials 20] [--bags-only]
        [--unpinned-baseline]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, Sequence

import numpy as np

from nodes.common.names import WALL_TYPES
from nodes.sim.settings import AgvConfig
from nodes.simrun.cli import main as agv_sim
from nodes.simrun.sweep import run_sweep, sample_sweep
from pipeline.launcher import HAVE_ROS, RosMaster

UNPINNED = ["sim_cpus:=any", "wheel_cpus:=any", "docking_cpus:=any", "runner_cpus:=any"]


def ros_campaign(
    trials: int, seed: int, rtf: float, work: Path, extra: Sequence[str] = ()
) -> Dict[str, Any]:
    master = RosMaster(work)
    out = work / ("campaign-unpinned" if extra else "campaign")
    try:
        argv = [
            "roslaunch",
            "agv_docking",
            "campaign.launch",
            f"out_dir:={out}",
            f"trials:={trials}",
            "wall:=both",
            f"seed:={seed}",
            f"real_time_factor:={rtf}",
            *extra,
        ]
        done = master.run(argv, timeout_s=3600)
        if done.returncode != 0 or not (out / "summary.json").is_file():
            raise RuntimeError(
                f"the campaign failed (exit {done.returncode}):\n{done.stdout[-3000:]}"
            )
    finally:
        master.close()
    summary: Dict[str, Any] = json.loads((out / "summary.json").read_text())
    summary["bags"] = str(out)
    return summary


def headless(trials: int, seed: int) -> Dict[str, Dict[int, Dict[str, Any]]]:
    """Outcome, docking distance and time of each trial, per wall type and trial index."""
    config = AgvConfig()
    results, _ = run_sweep(config, sample_sweep(config, WALL_TYPES, trials, seed))
    return {
        r.trials.wall: {
            i: {
                "outcome": str(r.outcome[i]),
                "distance": float(r.docking_distance_mm[i]),
                "time": float(r.docking_time_s[i]),
            }
            for i in range(len(r.outcome))
        }
        for r in results
    }


def ros_trials(bags: Path) -> Dict[str, Dict[int, Dict[str, Any]]]:
    """The same from the campaign's /trial/result messages."""
    from rosbags.highlevel import AnyReader

    from nodes.common import topics

    found: Dict[str, Dict[int, Dict[str, Any]]] = {"straight": {}, "L": {}}
    for path in sorted(bags.glob("*.bag")):
        with AnyReader([path]) as reader:
            conn = next(c for c in reader.connections if c.topic == topics.RESULT)
            _, _, raw = next(reader.messages(connections=[conn]))
            result = json.loads(reader.deserialize(raw, conn.msgtype).data)
        wall, index = path.stem.split("_")
        found[wall][int(index)] = {
            "outcome": result["outcome"],
            "distance": result["docking_distance_mm"],
            "time": result["docking_time_s"],
        }
    return found


def compare(ros: Dict[str, Any], head: Dict[str, Any]) -> None:
    """Per wall type: medians ROS / headless over the trials docked in both, and how far
    the single trials' docking distances are apart."""
    for wall, trials in ros.items():
        both = [
            i for i, r in trials.items() if r["outcome"] == head[wall][i]["outcome"] == "docked"
        ]
        if not both:
            continue
        med = {
            k: (
                float(np.median([trials[i][k] for i in both])),
                float(np.median([head[wall][i][k] for i in both])),
            )
            for k in ("distance", "time")
        }
        gaps = np.abs([trials[i]["distance"] - head[wall][i]["distance"] for i in both])
        print(
            f"{wall:8s} median docking distance: ROS {med['distance'][0]:.0f} mm, headless "
            f"{med['distance'][1]:.0f} mm (ratio {med['distance'][0] / med['distance'][1]:.3f}); "
            f"time: ROS {med['time'][0]:.2f} s, headless {med['time'][1]:.2f} s "
            f"(ratio {med['time'][0] / med['time'][1]:.3f}); per trial |ROS - headless| "
            f"distance: median {np.median(gaps):.2f} mm, max {gaps.max():.2f} mm, "
            f"{int((gaps <= 0.5).sum())}/{len(gaps)} within 0.5 mm "
            f"({len(trials) - len(both)} not docked in both)"
        )


LIGHT = ["--record-hz", "5", "--no-scan", "--jobs", "2"]


def bag_rate(trials: int, work: Path, extra: Sequence[str] = ()) -> Dict[str, float]:
    out = work / ("headless-bags" + "-".join(extra))
    per_wall = max(1, trials // 2)  # --bag-trials counts both wall types
    argv = ["run", "--wall", "both", "--trials", str(per_wall), "--out", str(out), "--json"]
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        code = agv_sim([*argv, *extra])
    seconds = time.perf_counter() - start
    if code != 0:
        raise RuntimeError("agv-sim run --out failed")
    size = sum(p.stat().st_size for p in out.glob("*.bag"))
    n = len(list(out.glob("*.bag")))
    return {
        "trials": n,
        "seconds": seconds,
        "trials_per_second": n / seconds,
        "megabytes_per_second": size / 1e6 / seconds,
        "megabytes_per_trial": size / 1e6 / n,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=20, help="ROS trials per wall type")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--rtf",
        type=float,
        default=100.0,
        help="requested real-time factor (lockstep caps it at what the nodes do)",
    )
    parser.add_argument("--bag-trials", type=int, default=20)
    parser.add_argument("--light-bag-trials", type=int, default=400)
    parser.add_argument("--bags-only", action="store_true", help="only the bag-writing rates")
    parser.add_argument(
        "--unpinned-baseline",
        action="store_true",
        help="also run the campaign with every node left unpinned (the launch files' *_cpus "
        "args set to any), and print the ratio",
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for label, trials, extra in (
            ("every topic, every step", args.bag_trials, ()),
            (" ".join(LIGHT), args.light_bag_trials, LIGHT),
        ):
            rates = bag_rate(trials, work, extra)
            print(
                f"agv-sim run --out ({label}): {rates['trials']} trials in "
                f"{rates['seconds']:.1f} s: {rates['trials_per_second']:.2f} trials/s, "
                f"{rates['megabytes_per_second']:.1f} MB/s "
                f"({rates['megabytes_per_trial']:.2f} MB a trial)"
            )
        if args.bags_only:
            return 0
        if not HAVE_ROS:
            print("ROS 1 is not installed: no campaign figures", file=sys.stderr)
            return 1
        ros = ros_campaign(args.trials, args.seed, args.rtf, work)
        ros_walls = ros_trials(Path(ros["bags"]))
        base = None
        if args.unpinned_baseline:
            base = ros_campaign(args.trials, args.seed, args.rtf, work, UNPINNED)
        head = headless(args.trials, args.seed)
    print(
        f"ROS campaign: {ros['trials']} trials, {ros['docked']} docked, "
        f"{ros['sim_seconds']:.0f} sim s in {ros['wall_seconds']:.0f} wall s: "
        f"real-time factor {ros['real_time_factor']:.1f}"
    )
    if base is not None:
        print(
            "same campaign with the nodes left unpinned (*_cpus:=any): real-time factor "
            f"{base['real_time_factor']:.1f}, {base['docked']} docked; pinned / unpinned "
            f"{ros['real_time_factor'] / base['real_time_factor']:.2f}"
        )
    compare(ros_walls, head)
    return 0


if __name__ == "__main__":
    sys.exit(main())
