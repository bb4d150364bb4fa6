"""Benchmark of the ROS drivers (issue: ROS 1 nodes that run docking trials and write bags).

1. A campaign through all ROS nodes (own roscore on a free port, lockstep simulator, as fast as
   the nodes go): the real-time factor it reaches (sim seconds / wall seconds of the campaign).
2. The same trials headless: medians of docking distance and time, ROS / headless.
3. The bag-writing rate of ``agv-sim run --out`` (trials/s and MB/s).

    .venv/bin/python bench/bench_ros.py [--trials 20] [--seed 0] [--bag-trials 20] [--bags-only]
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
from typing import Any, Dict, List, Sequence

import numpy as np

from nodes.rosio.launcher import HAVE_ROS, RosMaster
from nodes.settings import AgvConfig
from nodes.sim.cli import main as agv_sim
from nodes.sim.sweep import run_sweep, sample_sweep


def ros_campaign(trials: int, seed: int, rtf: float, work: Path) -> Dict[str, Any]:
    master = RosMaster(work)
    try:
        out = work / "campaign"
        argv = [
            "roslaunch",
            "agv_docking",
            "campaign.launch",
            f"out_dir:={out}",
            f"trials:={trials}",
            "wall:=both",
            f"seed:={seed}",
            f"real_time_factor:={rtf}",
        ]
        done = master.run(argv, timeout_s=3600)
        if done.returncode != 0:
            raise RuntimeError(done.stdout[-2000:])
    finally:
        master.close()
    summary: Dict[str, Any] = json.loads((out / "summary.json").read_text())
    summary["bags"] = str(out)
    return summary


def headless(trials: int, seed: int) -> Dict[str, Dict[str, float]]:
    """Median docking distance and time of the docked trials, per wall type."""
    config = AgvConfig()
    results, _ = run_sweep(config, sample_sweep(config, ["straight", "L"], trials, seed))
    return {
        r.trials.wall: {
            "distance": float(np.median(r.docking_distance_mm[r.docked])),
            "time": float(np.median(r.docking_time_s[r.docked])),
        }
        for r in results
    }


def ros_medians(bags: Path) -> Dict[str, Dict[str, float]]:
    """The same medians from the campaign's /trial/result messages."""
    from rosbags.highlevel import AnyReader

    from nodes import topics

    found: Dict[str, List[Dict[str, Any]]] = {"straight": [], "L": []}
    for path in sorted(bags.glob("*.bag")):
        with AnyReader([path]) as reader:
            conn = next(c for c in reader.connections if c.topic == topics.RESULT)
            _, _, raw = next(reader.messages(connections=[conn]))
            result = json.loads(reader.deserialize(raw, conn.msgtype).data)
        if result["outcome"] == "docked":
            found[path.name.split("_")[0]].append(result)
    return {
        wall: {
            "distance": float(np.median([r["docking_distance_mm"] for r in rs])),
            "time": float(np.median([r["docking_time_s"] for r in rs])),
        }
        for wall, rs in found.items()
        if rs
    }


LIGHT = ["--record-hz", "5", "--no-scan", "--jobs", "2"]


def bag_rate(trials: int, work: Path, extra: Sequence[str] = ()) -> Dict[str, float]:
    out = work / ("headless-bags" + "-".join(extra))
    argv = ["run", "--wall", "both", "--trials", str(trials // 2), "--out", str(out), "--json"]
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
        ros_walls = ros_medians(Path(ros["bags"]))
        head = headless(args.trials, args.seed)
    print(
        f"ROS campaign: {ros['trials']} trials, {ros['docked']} docked, "
        f"{ros['sim_seconds']:.0f} sim s in {ros['wall_seconds']:.0f} wall s: "
        f"real-time factor {ros['real_time_factor']:.1f}"
    )
    for wall, med in ros_walls.items():
        h = head[wall]
        print(
            f"{wall:8s} median docking distance: ROS {med['distance']:.0f} mm, headless "
            f"{h['distance']:.0f} mm (ratio {med['distance'] / h['distance']:.3f}); "
            f"time: ROS {med['time']:.2f} s, headless {h['time']:.2f} s "
            f"(ratio {med['time'] / h['time']:.3f})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
