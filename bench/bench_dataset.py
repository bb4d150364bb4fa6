"""Benchmark of the dataset build (issue: dataset build with rosbags).

Writes a headless sweep of trial bags (the main job's light form by default), then times, on
the same bags and in the same run: a raw rosbags loop that only reads and deserialises the
topics the build reads, ``agv-dataset build --jobs 1`` and ``--jobs 2``. Prints messages/s and
MB/s (bag bytes) for each, the ratios build / raw and jobs 2 / jobs 1 (medians of repeats).

    .venv/bin/python bench/bench_dataset.py [--trials 120] [--repeats 3] [--full]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, List

from dataset.build import BuildConfig, build
from dataset.profiles import AGV
from nodes.bags.bagfile import typestore
from nodes.simrun.cli import main as agv_sim


def raw_loop(bags: List[Path]) -> int:
    """Read and deserialise the build's topics with rosbags only; returns messages read."""
    from rosbags.rosbag1 import Reader

    store, wanted, count = typestore(), set(AGV.wanted()), 0
    for path in bags:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if c.topic in wanted]
            for conn, _, raw in reader.messages(connections=conns):
                store.deserialize_ros1(raw, conn.msgtype)
                count += 1
    return count


def timed(fn: Any, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=120, help="trials per wall type")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--full", action="store_true", help="full-rate bags with /scan")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-dataset-"))
    try:
        bags_dir = work / "bags"
        light = [] if args.full else ["--record-hz", "5", "--no-scan"]
        with contextlib.redirect_stdout(io.StringIO()):  # agv-sim's summary JSON
            agv_sim(
                [
                    "run",
                    "--trials",
                    str(args.trials),
                    "--seed",
                    "11",
                    "--out",
                    str(bags_dir),
                    "--json",
                    "--jobs",
                    "2",
                    *light,
                ]
            )
        bags = sorted(bags_dir.glob("*.bag"))
        size_mb = sum(p.stat().st_size for p in bags) / 1e6
        messages = raw_loop(bags)

        def run_build(jobs: int) -> None:
            config = BuildConfig((bags_dir,), work / f"ds{jobs}", jobs=jobs, force=True)
            build(config, warn=lambda line: None)

        seconds = {
            "raw rosbags loop": timed(lambda: raw_loop(bags), args.repeats),
            "build --jobs 1": timed(lambda: run_build(1), args.repeats),
            "build --jobs 2": timed(lambda: run_build(2), args.repeats),
        }
        report: Dict[str, Any] = {"bags": len(bags), "messages": messages, "MB": round(size_mb, 1)}
        print(
            f"{len(bags)} bags, {messages} messages read, {size_mb:.1f} MB "
            f"(median of {args.repeats})"
        )
        for name, s in seconds.items():
            print(f"  {name:18s} {s:6.2f} s  {messages / s:9.0f} msg/s  {size_mb / s:6.1f} MB/s")
            report[name] = {"seconds": s, "messages_per_s": messages / s, "MB_per_s": size_mb / s}
        raw, one, two = seconds.values()
        report["build_over_raw"] = raw / one
        report["jobs2_over_jobs1"] = one / two
        print(f"  build --jobs 1 / raw loop speed: {raw / one:.2f} (target >= 0.8)")
        print(f"  --jobs 2 / --jobs 1 speed:       {one / two:.2f} (target >= 1.6)")
        print(json.dumps(report))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
