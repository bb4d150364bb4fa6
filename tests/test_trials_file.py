"""agv-sim run --trials-file: starts from a table (a dataset's trials.parquet as it is), each
row --repeats times, per_trial in --json; bad rows named in one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from dataset.cli import main as dataset_main
from nodes.simrun.cli import main

ROWS = [
    {
        "trial": "mine/a",
        "wall_type": "straight",
        "distance_from_wall": 520.0,
        "rotation_angle": 0.05,
        "base_speed": 2.6,
        "distance_setpoint": 400.0,
    },
    {
        "trial": "mine/b",
        "wall_type": "L",
        "distance_from_wall": 600.0,
        "rotation_angle": -0.1,
        "base_speed": 2.7,
        "distance_setpoint": 450.0,
        "front_setpoint": 300.0,
        "end_wall_ahead": 3500.0,
    },
    {
        "trial": "mine/c",
        "wall_type": "straight",
        "distance_from_wall": 700.0,
        "rotation_angle": 0.2,
        "base_speed": 2.5,
        "distance_setpoint": 350.0,
    },
]


def _run(argv: list, capsys: pytest.CaptureFixture[str]) -> dict:
    assert main(["run", *argv, "--json", "--quiet"]) == 0
    return dict(json.loads(capsys.readouterr().out))


def test_rows_run_repeats_times_and_report_per_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "starts.csv"
    pd.DataFrame(ROWS).to_csv(table, index=False)
    argv = ["--trials-file", str(table), "--repeats", "3", "--seed", "2"]
    summary = _run(argv, capsys)
    assert summary["trials"] == 9 and summary["repeats"] == 3
    rows = summary["per_trial"]
    assert [r["trial"] for r in rows] == ["mine/a", "mine/b", "mine/c"]
    for row in rows:
        assert sum(row["outcomes"].values()) == 3
        q = row["docking_distance_mm"]
        assert q["p05"] <= q["p50"] <= q["p95"]
    # the corner 3.5 m ahead bounds the L row's docking
    assert rows[1]["docking_distance_mm"]["p95"] < 3500.0
    assert _run(argv, capsys)["per_trial"] == rows  # the same seed, the same trials


def test_a_dataset_s_trials_table_works_as_is(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bags = tmp_path / "bags"
    light = ["--quiet", "--no-scan", "--record-hz", "5"]
    assert main(["run", "--trials", "3", "--seed", "5", "--out", str(bags), *light]) == 0
    assert dataset_main(["build", str(bags), "-o", str(tmp_path / "ds"), "--quiet"]) == 0
    capsys.readouterr()
    trials = pd.read_parquet(tmp_path / "ds" / "trials.parquet")
    summary = _run(["--trials-file", str(tmp_path / "ds" / "trials.parquet")], capsys)
    rows = {r["trial"]: r for r in summary["per_trial"]}
    assert set(rows) == set(trials["trial"])
    for _, trial in trials.iterrows():
        row = rows[trial["trial"]]
        assert row["outcomes"] == {"docked": 1}
        # other noise, the same start (and corner): a docking distance of the same size
        replay = row["docking_distance_mm"]["p50"]
        tolerance = 150.0 if trial["wall_type"] == "L" else 1500.0
        assert abs(replay - trial["docking_distance"]) < tolerance, (trial["trial"], replay)
    assert np.isfinite(trials["end_wall_ahead"][trials["wall_type"] == "L"]).all()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda f: f.drop(columns=["base_speed"]), "missing columns base_speed"),
        (lambda f: f.drop(columns=["end_wall_ahead"]), "row 1 (mine/b): an L row needs"),
        (lambda f: f.assign(distance_setpoint=100.0), "row 0 (mine/a): distance setpoint 100"),
        (lambda f: f.assign(distance_from_wall=90.0), "row 0 (mine/a): distance_from_wall 90"),
        (lambda f: f.assign(wall_type="U"), "row 0 (mine/a): wall_type 'U'"),
        (lambda f: f.assign(trial="same"), "trial names repeat (same)"),
        (lambda f: f.iloc[:0], "no rows"),
    ],
)
def test_a_bad_row_is_named_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change, message: str
) -> None:
    table = tmp_path / "starts.csv"
    change(pd.DataFrame(ROWS)).to_csv(table, index=False)
    assert main(["run", "--trials-file", str(table), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_trials_file_excludes_sampling_flags(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = tmp_path / "starts.csv"
    pd.DataFrame(ROWS).to_csv(table, index=False)
    assert main(["run", "--trials-file", str(table), "--trials", "5", "--quiet"]) == 2
    assert "no --wall or --trials" in capsys.readouterr().err
    assert main(["run", "--repeats", "3", "--quiet"]) == 2
    assert "--repeats: needs --trials-file" in capsys.readouterr().err
    assert main(["run", "--trials-file", str(tmp_path / "none.csv"), "--quiet"]) == 2
    assert "no such file" in capsys.readouterr().err
