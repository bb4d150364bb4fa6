"""agv-dataset: golden tables from a synthetic bag, every bad-input path, legacy logs, plots."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any, Dict, List

import numpy as np
import pandas as pd
import pytest

from dataset import tables
from dataset.cli import main
from dataset.errors import SkipSource
from dataset.legacy import RIDES_500_2_HEADER, read_ride
from nodes.bags import messages as m
from nodes.bags.bagfile import TrialBagWriter
from nodes.common import topics
from nodes.common.topics import Message
from nodes.control.geometry import get_angle, get_distance_from_wall
from nodes.sim.settings import AgvConfig
from nodes.simrun.recording import run_metadata

LEGACY = Path(__file__).resolve().parents[2] / "shared" / "data" / "legacy-robot"
S = 1_000_000_000
META = {
    "schema_version": 1,
    "trial_id": 7,
    "noise_seed": 123,
    "wall": "L",
    "initial_pose": {"x_mm": 0.0, "y_mm": -400.0, "yaw_rad": 0.05},
    "distance_mm": 400.0,
    "angle_rad": 0.05,
    "distance_setpoint_mm": 500.0,
    "front_setpoint_mm": 250.0,
    "base_speed_rad_s": 2.5,
    **run_metadata(AgvConfig(), "default", "pololu", "agv-sim"),
}
RESULT = {
    "outcome": "docked",
    "docking_time_s": 0.4,
    "docking_distance_mm": 12.0,
    "distance_error_mm": 1.5,
    "angle_error_rad": -0.002,
    "front_error_mm": 0.5,
    "collided": False,
}


def telemetry(front: float, rear: float, k: float, phase: float = 1.0) -> List[float]:
    values = dict.fromkeys(topics.TELEMETRY_FIELDS, k)
    values.update(front_mm=front, rear_mm=rear, distance_setpoint_mm=500.0, phase_code=phase)
    return [values[name] for name in topics.TELEMETRY_FIELDS]


def write_golden(path: Path) -> None:
    """Three steps 0.2 s apart; the first has an invalid front reading (0). Before them an
    idle step (phase 0) with stale readings, as a ROS bag has before the docking starts."""
    writer = TrialBagWriter(path)
    writer.write(m.text_message(topics.METADATA, S - S // 10, json.dumps(META)))
    writer.write(m.telemetry_message(S - S // 10, telemetry(999.0, 999.0, 9.0, phase=0.0)))
    sides = [(0.0, 300.0), (310.0, 320.0), (330.0, 331.0)]
    poses = [(0.0, -400.0, 0.0), (3.0, -404.0, 0.0), (3.0, -404.0 + 5.0 + 3.0, 0.0)]
    for k, ((front, rear), pose) in enumerate(zip(sides, poses)):
        stamp = S + k * S // 5
        writer.write(m.telemetry_message(stamp, telemetry(front, rear, float(k))))
        writer.write(m.joint_state_message(stamp, [k, k], [2.0 + k, 3.0 + k]))
        writer.write(m.odometry_message(stamp, pose, 0.0, 0.0))
        writer.write(m.scalar_message(topics.LEFT_SETPOINT, stamp, 10.0 + k))
        writer.write(m.scalar_message(topics.RIGHT_SETPOINT, stamp, 20.0 + k))
        writer.write(m.scalar_message(topics.LEFT_PWM, stamp, 100.0 + k))
        writer.write(m.scalar_message(topics.RIGHT_PWM, stamp, 200.0 + k))
    writer.write(m.text_message(topics.PHASE, S, "approach"))
    writer.write(m.text_message(topics.PHASE, S + 2 * S // 5, "docked"))
    writer.write(m.text_message(topics.RESULT, S + 2 * S // 5, json.dumps(RESULT)))
    writer.close()


def build(argv: List[str]) -> int:
    return main(["build", *argv, "--quiet"])


@pytest.fixture()
def golden(tmp_path: Path) -> Path:
    folder = tmp_path / "run"
    folder.mkdir()
    write_golden(folder / "L_00007.bag")
    return folder


def test_golden_bag_gives_exactly_the_expected_tables(golden: Path, tmp_path: Path) -> None:
    out = tmp_path / "ds"
    assert build([str(golden), "-o", str(out)]) == 0
    data = tables.read_dataset(out)
    bag = golden / "L_00007.bag"
    angle = float(get_angle(10.0))
    expected_trial = {
        "trial": "run/L_00007",
        "trial_id": 7,
        "source": str(bag),
        "sha256": data["manifest"]["sources"][0]["sha256"],
        "driver": "agv-sim",
        "wall_type": "L",
        "sensor": "pololu",
        "controller": "default",
        "config_hash": META["config_hash"],
        "noise_seed": "123",
        "base_speed": 2.5,
        "distance_from_wall": float(get_distance_from_wall(310.0, 320.0)),
        "rotation_angle": angle,
        "distance_setpoint": 500.0,
        "front_setpoint": 250.0,
        "outcome": "docked",
        "docking_time": 0.4,
        "docking_distance": 13.0,  # 5 mm (a 3-4-5 triangle), then 8 mm
        "distance_source": "ground_truth",
        "distance_error_mm": 1.5,
        "angle_error_rad": -0.002,
        "front_error_mm": 0.5,
        "steps": 3,
    }
    pd.testing.assert_frame_equal(data["trials"], tables.trials_frame([expected_trial]))
    steps = data["steps"]
    assert list(steps.columns) == list(tables.STEP_COLUMNS)
    assert steps["time_s"].tolist() == pytest.approx([0.0, 0.2, 0.4])
    assert steps["front_mm"].tolist() == [0.0, 310.0, 330.0]
    assert steps["angle_rad"].tolist() == [0.0, 1.0, 2.0]
    assert steps["left_speed_rad_s"].tolist() == [2.0, 3.0, 4.0]
    assert steps["right_setpoint_rad_s"].tolist() == [20.0, 21.0, 22.0]
    assert steps["left_pwm"].tolist() == [100.0, 101.0, 102.0]
    assert steps["phase"].tolist() == ["approach", "approach", "docked"]
    assert steps["y_mm"].tolist() == pytest.approx([-400.0, -404.0, -396.0])
    assert (steps["trial"] == "run/L_00007").all()
    manifest = data["manifest"]
    assert manifest["counts"] == {"L": {"docked": 1}}
    assert manifest["schema_version"] == tables.SCHEMA_VERSION and manifest["skipped"] == []
    assert manifest["command"][:2] == ["agv-dataset", "build"]
    assert {"rosbags", "pandas", "python"} <= set(manifest["versions"])


def write_bytes(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


def bad_sources(golden: Path) -> Dict[str, Path]:
    whole = (golden / "L_00007.bag").read_bytes()
    clock_only = golden / "clock_only.bag"
    writer = TrialBagWriter(clock_only)
    writer.write(m.clock_message(S))
    writer.close()
    return {
        "empty file": write_bytes(golden, "empty.bag", b""),
        "not a readable ROS 1 bag": write_bytes(golden, "truncated.bag", whole[: len(whole) // 2]),
        "not a readable ROS 1 bag (": write_bytes(
            golden, "corrupt.bag", b"#ROSBAG V2.0\n" + bytes(500)
        ),
        "missing required topics: /trial/metadata, /trial/result, /docking/telemetry": clock_only,
    }


def test_each_bad_bag_is_skipped_with_its_reason(
    golden: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = bad_sources(golden)
    notes = write_bytes(tmp_path, "notes.txt", b"not a bag at all\n")
    out = tmp_path / "ds"
    assert build([str(golden), str(notes), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    skipped = {
        Path(s["path"]).name: s["reason"] for s in tables.read_dataset(out)["manifest"]["skipped"]
    }
    for reason, path in bad.items():
        assert skipped[path.name].startswith(reason)
        assert f"skipped {path}: {reason}" in err
    assert skipped["notes.txt"].startswith("not a readable ROS 1 bag")
    assert len(tables.read_dataset(out)["trials"]) == 1


def test_strict_makes_a_skip_fatal_and_writes_nothing(
    golden: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_bytes(golden, "empty.bag", b"")
    out = tmp_path / "ds"
    assert build([str(golden), "-o", str(out), "--strict"]) == 2
    assert "empty.bag: empty file (--strict)" in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob(".ds*"))


def test_nothing_usable_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_bytes(tmp_path, "empty.bag", b"")
    assert build([str(tmp_path), "-o", str(tmp_path / "ds")]) == 2
    assert "nothing usable read: all 1 sources were skipped" in capsys.readouterr().err
    assert build([str(tmp_path / "nowhere"), "-o", str(tmp_path / "ds")]) == 2
    assert "nowhere: no such file or folder" in capsys.readouterr().err


def test_existing_output_needs_force(
    golden: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ds"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    assert build([str(golden), "-o", str(out)]) == 2
    assert "already exists and is not empty (use --force" in capsys.readouterr().err
    assert (out / "mine.txt").read_text() == "keep me"
    assert build([str(golden), "-o", str(out), "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [tables.TRIALS_FILE, tables.STEPS_FILE, tables.MANIFEST_FILE]
    )


def test_failed_build_leaves_no_partial_tables(
    golden: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    out = tmp_path / "ds"
    original = pd.DataFrame.to_parquet
    calls = {"n": 0}

    def fail_second(self: pd.DataFrame, *args: Any, **kwargs: Any) -> Any:
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError("disk full")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(pd.DataFrame, "to_parquet", fail_second)
    assert build([str(golden), "-o", str(out)]) == 1
    assert "agv-dataset: error: disk full; nothing written" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [golden]


def test_two_jobs_give_the_same_tables(golden: Path, tmp_path: Path) -> None:
    for k in range(1, 4):
        shutil.copy(golden / "L_00007.bag", golden / f"L_0000{k}.bag")
    assert build([str(golden), "-o", str(tmp_path / "one")]) == 0
    assert build([str(golden), "-o", str(tmp_path / "two"), "--jobs", "2"]) == 0
    one, two = tables.read_dataset(tmp_path / "one"), tables.read_dataset(tmp_path / "two")
    pd.testing.assert_frame_equal(one["trials"], two["trials"])
    pd.testing.assert_frame_equal(one["steps"], two["steps"])


def test_headless_bags_give_the_sweep_results(tmp_path: Path) -> None:
    from nodes.simrun.cli import main as sim

    bags = tmp_path / "sweep"
    assert sim(["run", "--trials", "2", "--seed", "4", "--out", str(bags), "--json"]) == 0
    assert (
        sim(
            [
                "run",
                "--trials",
                "2",
                "--seed",
                "4",
                "--out",
                str(tmp_path / "lean"),
                "--record-hz",
                "5",
                "--no-scan",
                "--json",
            ]
        )
        == 0
    )
    assert build([str(bags), str(tmp_path / "lean"), "-o", str(tmp_path / "ds")]) == 0
    trials = tables.read_dataset(tmp_path / "ds")["trials"].set_index("trial")
    summary = {}
    for folder in (bags, tmp_path / "lean"):
        for bag in folder.glob("*.bag"):
            from rosbags.highlevel import AnyReader

            with AnyReader([bag]) as reader:
                conn = next(c for c in reader.connections if c.topic == topics.RESULT)
                raw = next(reader.messages([conn]))[2]
                summary[f"{folder.name}/{bag.stem}"] = json.loads(
                    reader.deserialize(raw, conn.msgtype).data
                )
    assert len(trials) == 8
    for key, result in summary.items():
        assert trials.loc[key, "docking_distance"] == pytest.approx(
            result["docking_distance_mm"], abs=0.5
        )
        assert trials.loc[key, "docking_time"] == pytest.approx(result["docking_time_s"])
    for name in ("straight_00000", "L_00001"):
        full, lean = trials.loc[f"sweep/{name}"], trials.loc[f"lean/{name}"]
        assert lean["docking_distance"] == pytest.approx(full["docking_distance"], abs=0.5)
        assert lean["distance_from_wall"] == full["distance_from_wall"]


NOISE_OFF = """
sim:
  noise: false
trials:
  distance_mm: [600.0, 600.0]
  angle_rad: [0.1, 0.1]
  wide_angle_share: 0.0
  base_speed_rad_s: [2.65, 2.65]
  distance_setpoint_mm: [500.0, 500.0]
  front_setpoint_mm: [250.0, 250.0]
controllers:
  default:
    stop:
      distance_tolerance_mm: 3.0
"""


def test_a_run_s_config_travels_into_its_dataset(tmp_path: Path) -> None:
    from nodes.simrun.cli import main as sim

    config = tmp_path / "noise-off.yaml"
    config.write_text(NOISE_OFF)
    for seed in ("1", "2"):
        argv = ["run", "--config", str(config), "--wall", "straight", "--trials", "2"]
        assert sim([*argv, "--seed", seed, "--out", str(tmp_path / f"s{seed}"), "--quiet"]) == 0
    assert build([str(tmp_path / "s1"), str(tmp_path / "s2"), "-o", str(tmp_path / "ds")]) == 0
    data = tables.read_dataset(tmp_path / "ds")
    # sim.noise false and zero-width ranges: every seed docks the same trial
    distances = data["trials"]["docking_distance"].to_numpy()
    assert len(distances) == 4 and np.ptp(distances) == 0.0
    configs = data["manifest"]["configs"]
    assert len(configs) == 1 and set(data["trials"]["config_hash"]) == set(configs)
    (recorded,) = configs.values()
    assert recorded["sim"]["noise"] is False and recorded["sim"]["pololu"]["noise_sigma_mm"] == 0
    assert recorded["controllers"]["default"]["stop"]["distance_tolerance_mm"] == 3.0
    assert recorded["trials"]["distance_mm"] == [600.0, 600.0]
    assert {s["config_hash"] for s in data["manifest"]["sources"]} == set(configs)


def test_sources_run_with_different_configs_are_not_pooled(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nodes.simrun.cli import main as sim

    config = tmp_path / "custom.yaml"
    config.write_text("controllers:\n  default:\n    stop:\n      distance_tolerance_mm: 3.0\n")
    run = ["run", "--wall", "straight", "--trials", "1", "--quiet", "--out"]
    assert sim([*run, str(tmp_path / "custom"), "--config", str(config)]) == 0
    assert sim([*run, str(tmp_path / "plain")]) == 0
    out = tmp_path / "ds"
    assert build([str(tmp_path / "custom"), str(tmp_path / "plain"), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "ran with different configs (controllers.default.stop.distance_tolerance_mm: " in err
    assert "3.0 != 2.0" in err or "2.0 != 3.0" in err
    assert not out.exists()


# --- legacy logs -------------------------------------------------------------------------

RIDE_500_2 = """Full Time,3.5
Full Distance,420
Base Speed,2.5
{header}
0,100.5,300.0,310.0,0.1,500.0,10.0,0.05,455.0,0.0,0.0,1,1,0,1,1,0
1,100.6,301.0,309.0,0.1,500.0,8.0,0.04,456.0,2.6,2.4,1,1,0,1,1,0
""".format(header=",".join(RIDES_500_2_HEADER))
RIDE_DAMAGED_HEADER = RIDE_500_2.replace(
    "time[s],front[mm],rear[mm],PID Align setpoint,PID Distance setpoint,error[mm]", "int,error[mm]"
)
NEW_HEADER = "front[mm],rear[mm],PID Align setpoint,PID Distance setpoint,error[mm],angle[rad]"
RIDE_NEW = (
    NEW_HEADER
    + """,distance[mm],time[s]
0.0,0.0,0.0,500.0,0.0,0.0,0.0,0.01
250.0,260.0,-0.2,500.0,10.0,0.05,400.0,0.02
252.0,258.0,-0.2,500.0,6.0,0.03,401.0,0.03
Full Time,2.25,0.0,0.0,0.0,0.0,0.0,0.0
Full Distance,333.0,0.0,0.0,0.0,0.0,0.0,0.0
"""
)


def test_legacy_forms_are_read_with_their_key_rows(tmp_path: Path) -> None:
    old = tmp_path / "ride_3.csv"
    old.write_text(RIDE_500_2)
    damaged = tmp_path / "ride_4.csv"
    damaged.write_text(RIDE_DAMAGED_HEADER)
    new = tmp_path / "ride_9_base_speed_2.8_without_rosbag.csv"
    new.write_text(RIDE_NEW)
    for path in (old, damaged):
        row, steps = read_ride(path).trial.as_dict(), read_ride(path).steps
        assert row["docking_distance"] == 420.0 and row["docking_time"] == 3.5
        assert row["base_speed"] == 2.5 and row["distance_setpoint"] == 500.0
        assert row["rotation_angle"] == pytest.approx(float(get_angle(10.0)))
        assert row["distance_from_wall"] == pytest.approx(
            float(get_distance_from_wall(300.0, 310.0))
        )
        assert steps["time_s"].tolist() == pytest.approx([0.0, 0.1])
        assert steps["left_speed_rad_s"].tolist() == [0.0, 2.4]
    row = read_ride(new).trial.as_dict()
    assert row["trial_id"] == 9 and row["base_speed"] == 2.8 and row["docking_distance"] == 333.0
    assert row["distance_from_wall"] == pytest.approx(float(get_distance_from_wall(250.0, 260.0)))


def test_legacy_rides_that_never_moved_are_skipped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "ride_1.csv").write_text(RIDE_500_2)
    (tmp_path / "ride_2.csv").write_text(RIDE_500_2.split("0,100.5")[0])
    (tmp_path / "ride_5.csv").write_text(RIDE_500_2.replace("Full Distance,420", "Full Distance,0"))
    out = tmp_path / "ds"
    assert main(["import-legacy", str(tmp_path), "-o", str(out), "--quiet"]) == 0
    reasons = {
        Path(s["path"]).name: s["reason"] for s in tables.read_dataset(out)["manifest"]["skipped"]
    }
    assert reasons == {
        "ride_2.csv": "empty log: the robot never moved",
        "ride_5.csv": "Full Distance is 0: the robot never moved",
    }
    assert "skipped " in capsys.readouterr().err


def test_truncated_legacy_logs_are_skipped_with_the_reason(tmp_path: Path) -> None:
    """A cut log once imported as a one-step ride with a wrong start, without a warning."""
    from dataset.legacy import read_ride

    ride = next(iter(sorted((LEGACY / "rides_500_2").glob("ride_1*.csv"))), None)
    if ride is None:
        pytest.skip("no shared legacy data")
    lines = ride.read_text().splitlines(keepends=True)
    cut_mid_row = tmp_path / "ride_1.csv"
    cut_mid_row.write_text("".join(lines[:40]) + lines[40][: len(lines[40]) // 3])
    with pytest.raises(SkipSource, match="truncated: its last row has"):
        read_ride(cut_mid_row)
    cut_at_row = tmp_path / "ride_2.csv"
    cut_at_row.write_text("".join(lines[:12]))
    with pytest.raises(SkipSource, match=r"truncated: its rows cover 0\.\d+ s of its Full Time"):
        read_ride(cut_at_row)
    assert read_ride(ride).trial.steps > 100  # the whole log still imports


def write_vc200_bag(path: Path, moving: bool) -> None:
    writer = TrialBagWriter(path)
    for k in range(5):
        stamp = S + k * S // 10
        for idx, value in ((4, 0.300 + 0.001 * k), (5, 0.310 + 0.001 * k)):
            fields = {
                "frame_id": f"Side{idx}",
                "radiation_type": 1,
                "field_of_view": 0.4,
                "min_range": 0.0,
                "max_range": 2.0,
                "range": value if moving else 0.0,
            }
            writer.write(Message(f"/robot_driver/laser_ruler/scan_{idx}", stamp, "range", fields))
        speed = 2.5 if moving else 0.0
        fields = {
            "frame_id": "",
            "name": ["vc200/left_wheel_joint", "vc200/right_wheel_joint"],
            "position": [speed * 0.1 * k, speed * 0.1 * k],
            "velocity": [speed, speed],
        }
        writer.write(Message("/joint_states", stamp, "joint_state", fields))
    writer.close()


def test_legacy_recordings_through_the_vc200_profile(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_vc200_bag(tmp_path / "moving.bag", True)
    write_vc200_bag(tmp_path / "still.bag", False)
    out = tmp_path / "ds"
    assert build([str(tmp_path), "--profile", "legacy-vc200", "-o", str(out)]) == 0
    data = tables.read_dataset(out)
    row = data["trials"].iloc[0]
    assert row["distance_source"] == "wheel_odometry"
    assert row["docking_distance"] == pytest.approx(47.3 * 2.5 * 0.4)
    assert row["distance_from_wall"] == pytest.approx(float(get_distance_from_wall(300.0, 310.0)))
    assert row["base_speed"] == pytest.approx(2.5)
    assert (
        "still.bag: no valid side readings on /robot_driver/laser_ruler/scan_4"
        in capsys.readouterr().err
    )


@pytest.mark.skipif(not LEGACY.is_dir(), reason="../shared/data/legacy-robot is not present")
def test_every_shared_legacy_ride_imports_and_matches_its_csv(tmp_path: Path) -> None:
    out = tmp_path / "legacy"
    assert main(["import-legacy", str(LEGACY), "-o", str(out), "--quiet"]) == 0
    data = tables.read_dataset(out)
    manifest, trials, steps = data["manifest"], data["trials"], data["steps"]
    csvs = sorted(LEGACY.rglob("*.csv"))
    assert len(trials) + len(manifest["skipped"]) == len(csvs)
    assert all(s["reason"] for s in manifest["skipped"])
    for _, row in trials.iterrows():
        text = Path(row["source"]).read_text()
        full = float(
            next(line for line in text.splitlines() if line.startswith("Full Distance")).split(",")[
                1
            ]
        )
        assert row["docking_distance"] == full
        first = steps[steps["trial"] == row["trial"]].iloc[0]
        assert row["rotation_angle"] == pytest.approx(first["angle_rad"], abs=1e-9)
        # rides_new_500 logs hold the formula's own distance; rides_500_2 logs computed theirs
        # from readings the log does not hold (up to 10 mm off the logged front/rear).
        tol = 0.01 if "rides_new_500" in row["source"] else 12.0
        assert row["distance_from_wall"] == pytest.approx(first["distance_mm"], abs=tol)
    names = {Path(s["path"]).name for s in manifest["sources"]}
    assert "ride_0.bag" in names  # the LaserScan bag beside a rides_500_2 log, hashed
    # each rides_500_2 row has the side wall fitted to its scan, close to the ToF estimate;
    # the rides without a bag have no laser values
    with_bag = steps["trial"].astype(str).str.startswith("rides_500_2")
    laser = steps[with_bag]
    assert laser["laser_fit_ok"].all() and not steps[~with_bag]["laser_fit_ok"].any()
    assert steps[~with_bag]["laser_distance_mm"].isna().all()
    assert (laser["laser_distance_mm"] - laser["distance_mm"]).abs().median() < 15.0
    assert (laser["laser_angle_rad"] - laser["angle_rad"]).abs().median() < 0.04


@pytest.mark.skipif(not LEGACY.is_dir(), reason="../shared/data/legacy-robot is not present")
def test_shared_full_recording_is_skipped_with_its_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = LEGACY / "full_recording"
    assert build([str(source), "--profile", "legacy-vc200", "-o", str(tmp_path / "ds")]) == 2
    err = capsys.readouterr().err
    assert "no valid side readings on /robot_driver/laser_ruler/scan_4" in err


def test_plot_trial_from_a_bag_and_a_ride_log(
    golden: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ride = tmp_path / "ride_3.csv"
    ride.write_text(RIDE_500_2)
    for source in (golden / "L_00007.bag", ride):
        out = tmp_path / f"{source.stem}.png"
        assert main(["plot-trial", str(source), "-o", str(out)]) == 0
        assert out.read_bytes()[:4] == b"\x89PNG"
    assert main(["plot-trial", str(tmp_path / "missing.bag"), "-o", str(tmp_path / "x.png")]) == 2
    assert "missing.bag: no such file" in capsys.readouterr().err
    empty = write_bytes(tmp_path, "empty.bag", b"")
    assert main(["plot-trial", str(empty), "-o", str(tmp_path / "x.png")]) == 2
    assert "empty.bag: empty file" in capsys.readouterr().err


def test_the_l_corner_varies_and_its_reading_is_in_the_table(tmp_path: Path) -> None:
    """Each L trial starts 3-6 m before the end wall (trials.end_wall_ahead_mm); the trials
    table records the forward lidars' reading at the start (initial_front_distance), which
    measures it, and the truth (end_wall_ahead); a straight wall's is missing or a side-wall
    hit, never an end wall."""
    from nodes.simrun.cli import main as sim_main

    bags = tmp_path / "bags"
    argv = ["run", "--trials", "6", "--seed", "3", "--out", str(bags), "--quiet", "--no-scan"]
    assert sim_main([*argv, "--record-hz", "5"]) == 0
    assert main(["build", str(bags), "-o", str(tmp_path / "ds"), "--quiet"]) == 0
    trials = tables.read_dataset(tmp_path / "ds")["trials"]
    corner = trials[trials["wall_type"] == "L"]
    ahead = corner["end_wall_ahead"].to_numpy()
    assert ((ahead >= 3000) & (ahead <= 6000)).all() and np.ptp(ahead) > 300
    reading = corner["initial_front_distance"].to_numpy()
    # the beams start ahead of the axle and may be angled: close to, not equal to, the truth;
    # a start angled toward the wall sees the side wall, nearer (the network also gets the
    # angle and distance that tell it so)
    close = np.abs(reading - ahead) < 0.15 * ahead
    assert close.sum() >= len(ahead) // 2 and (reading < 1.15 * ahead).all(), (reading, ahead)
    straight = trials[trials["wall_type"] == "straight"]
    assert straight["end_wall_ahead"].isna().all()
    assert (straight["initial_front_distance"].fillna(0) < 3000).all()
