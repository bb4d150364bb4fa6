"""Benchmark of the docking-distance network (issue: torch training and evaluation).

Times ``agv-model train`` on a dataset of >= 5,000 simulated trials (median of repeats) and a
single TorchScript prediction through ``model.predictor.Predictor`` (median of many calls),
and prints the test-split MAE against the noise floor and the best baseline per wall type.

    .venv/bin/python bench/bench_model.py --data data/sweep [--repeats 3]
    .venv/bin/python bench/bench_model.py            # builds a 2 x 2,500-trial sweep first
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

from dataset.cli import main as agv_dataset
from model.cli import main as agv_model
from model.predictor import Predictor
from nodes.simrun.cli import main as agv_sim


def make_dataset(work: Path, trials: int) -> Path:
    bags, data = work / "bags", work / "data"
    with contextlib.redirect_stdout(io.StringIO()):
        agv_sim(
            [
                "run",
                "--trials",
                str(trials),
                "--seed",
                "0",
                "--out",
                str(bags),
                "--json",
                "--record-hz",
                "5",
                "--no-scan",
                "--jobs",
                "2",
            ]
        )
    agv_dataset(["build", str(bags), "-o", str(data), "--jobs", "2", "--quiet"])
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, help="dataset folder (default: build one)")
    parser.add_argument("--trials", type=int, default=2500, help="per wall type, when building")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--calls", type=int, default=2000, help="single predictions timed")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bench-model-"))
    try:
        data = args.data or make_dataset(work, args.trials)
        seconds = []
        for k in range(args.repeats):
            out = work / f"model{k}"
            start = time.perf_counter()
            agv_model(["train", str(data), "-o", str(out), "--quiet", "--force"])
            seconds.append(time.perf_counter() - start)
        trials = len(json.loads((out / "config.json").read_text())["split"]["train"])
        print(
            f"train: median {statistics.median(seconds):.1f} s over {args.repeats} runs "
            f"({trials} training trials; target <= 60 s)"
        )
        predictor = Predictor(str(out / "model.ts"))
        values = {
            "distance_from_wall": 420.0,
            "rotation_angle": 0.1,
            "distance_setpoint": 500.0,
            "base_speed": 2.6,
            "front_setpoint": 250.0,
            "initial_front_distance": 4200.0,
        }
        for _ in range(100):
            predictor.predict("straight", values)
        times = []
        for _ in range(args.calls):
            start = time.perf_counter()
            predictor.predict("straight", values)
            times.append(time.perf_counter() - start)
        import torch

        row = [values[f] if f != "front_setpoint" else 0.0 for f in predictor.features]
        x, wall = torch.tensor([row]), torch.tensor([0])
        raw = []
        with torch.inference_mode():
            for _ in range(args.calls):
                start = time.perf_counter()
                predictor.module(x, wall)
                raw.append(time.perf_counter() - start)
        print(f"TorchScript forward alone (one row): median {1e6 * statistics.median(raw):.0f} us")
        print(
            "TorchScript single prediction (Predictor.predict, dict in, floats out): "
            f"median {1e6 * statistics.median(times):.0f} us, "
            f"p95 {1e6 * sorted(times)[int(0.95 * len(times))]:.0f} us (target <= 100 us)"
        )
        report = work / "report"
        with contextlib.redirect_stdout(io.StringIO()):
            agv_model(["evaluate", str(out), str(data), "-o", str(report)])
        comparison = json.loads((report / "metrics.json").read_text())["comparison"]
        for wall, row in comparison.items():
            print(
                f"{wall}: test MAE {row['network_mae_mm']:.2f} mm = "
                f"{row['mae_over_noise_floor']:.2f} x noise floor "
                f"({row['noise_floor_mm']:.2f} mm), "
                f"{row['mae_over_best_baseline']:.2f} x {row['best_baseline']} "
                f"({row['best_baseline_mae_mm']:.2f} mm), interval coverage "
                f"{100 * row['interval_coverage']:.1f} %"
            )
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
