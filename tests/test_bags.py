"""Headless trial bags: layout, readability (rosbags and Debian's rosbag), no half bags."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from nodes import topics
from nodes.settings import AgvConfig
from nodes.sim import recording
from nodes.sim.cli import main
from nodes.sim.sweep import run_sweep, sample_sweep

CONFIG = AgvConfig()


@pytest.fixture(scope="module")
def bag_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bags")
    assert (
        main(["run", "--wall", "both", "--trials", "1", "--seed", "3", "--out", str(out), "--json"])
        == 0
    )
    return out


def test_one_bag_per_trial_with_every_topic(bag_dir: Path) -> None:
    bags = sorted(p.name for p in bag_dir.glob("*.bag"))
    assert bags == ["L_00000.bag", "straight_00000.bag"]
    assert not list(bag_dir.glob("*.part"))
    with AnyReader([bag_dir / "straight_00000.bag"]) as reader:
        present = {c.topic for c in reader.connections}
        assert set(topics.all_topics()) <= present
        metadata = result = None
        for conn, _, raw in reader.messages():
            if conn.topic == topics.METADATA:
                metadata = json.loads(reader.deserialize(raw, conn.msgtype).data)
            if conn.topic == topics.RESULT:
                result = json.loads(reader.deserialize(raw, conn.msgtype).data)
    assert metadata is not None and result is not None
    for key in (
        "noise_seed",
        "wall",
        "initial_pose",
        "distance_setpoint_mm",
        "base_speed_rad_s",
        "sensor",
        "config_hash",
    ):
        assert key in metadata
    assert result["outcome"] == "docked"
    summary = json.loads((bag_dir / "summary.json").read_text())
    assert summary["trials"] == 2


def test_bag_result_matches_the_sweep(bag_dir: Path) -> None:
    sets = sample_sweep(CONFIG, ["straight"], 1, seed=3)
    results, _ = run_sweep(CONFIG, sets)
    with AnyReader([bag_dir / "straight_00000.bag"]) as reader:
        conn = next(c for c in reader.connections if c.topic == topics.RESULT)
        _, _, raw = next(reader.messages(connections=[conn]))
        result = json.loads(reader.deserialize(raw, conn.msgtype).data)
    assert result["docking_distance_mm"] == pytest.approx(results[0].docking_distance_mm[0])


def test_ranges_are_in_millimetres_and_joint_states_in_legacy_order(bag_dir: Path) -> None:
    with AnyReader([bag_dir / "straight_00000.bag"]) as reader:
        side = next(c for c in reader.connections if c.topic == topics.POLOLU_TOPIC.format(2))
        _, _, raw = next(reader.messages(connections=[side]))
        msg = reader.deserialize(raw, side.msgtype)
        assert msg.max_range == 2000.0 and 100.0 < msg.range < 1000.0
        joints = next(c for c in reader.connections if c.topic == topics.JOINT_STATES)
        _, _, raw = next(reader.messages(connections=[joints]))
        assert list(reader.deserialize(raw, joints.msgtype).name) == list(topics.JOINT_NAMES)


@pytest.mark.skipif(shutil.which("rosbag") is None, reason="Debian's rosbag is not installed")
def test_debian_rosbag_reads_the_bag(bag_dir: Path) -> None:
    out = subprocess.run(
        ["rosbag", "info", str(bag_dir / "L_00000.bag")], capture_output=True, text=True, check=True
    ).stdout
    assert "/mega_driver/pololu/scan_0" in out and "sensor_msgs/LaserScan" in out


def test_interrupted_recording_leaves_no_bag(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = {"n": 0}
    original = recording.BagRecorder.__call__

    def interrupt(self: recording.BagRecorder, rec: object) -> None:
        calls["n"] += 1
        if calls["n"] == 50:
            raise KeyboardInterrupt
        original(self, rec)  # type: ignore[arg-type]

    monkeypatch.setattr(recording.BagRecorder, "__call__", interrupt)
    sets = sample_sweep(CONFIG, ["straight"], 2, seed=1)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(CONFIG, sets, out_dir=tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_out_folder_with_bags_needs_force(
    bag_dir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--trials", "1", "--out", str(bag_dir)]) == 2
    assert "--force" in capsys.readouterr().err
