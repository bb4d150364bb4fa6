"""Headless trial bags: layout, readability (rosbags and Debian's rosbag), no half bags."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from nodes.bags import messages as m
from nodes.bags import ros1wire
from nodes.bags.bagfile import TrialBagWriter, typestore
from nodes.common import topics
from nodes.sim.settings import AgvConfig
from nodes.simrun import recording
from nodes.simrun.cli import main
from nodes.simrun.sweep import RecordOptions, run_sweep, sample_sweep
from tests.rosbags_oracle import RosbagsEncoder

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


def test_force_replaces_the_old_run_and_keeps_other_files(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", "--trials", "2", "--out", str(out), "--quiet", "--no-scan"]) == 0
    (out / "notes.txt").write_text("mine")
    (out / "L_00007.bag.part").write_bytes(b"half")
    argv = ["run", "--trials", "1", "--out", str(out), "--quiet", "--no-scan", "--force"]
    assert main(argv) == 0
    # the folder holds one run only: fewer trials leave no bag of the old run behind
    assert sorted(p.name for p in out.glob("*.bag*")) == ["L_00000.bag", "straight_00000.bag"]
    assert (out / "notes.txt").read_text() == "mine" and not (out / ".agv-sim.lock").exists()


def test_a_second_writer_into_one_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import os

    out = tmp_path / "run"
    out.mkdir()
    (out / ".agv-sim.lock").write_text(str(os.getppid()))  # a live process holds it
    assert main(["run", "--trials", "1", "--out", str(out), "--quiet"]) == 2
    assert f"another agv-sim (pid {os.getppid()}) is writing into it" in capsys.readouterr().err
    assert not list(out.glob("*.bag"))
    (out / ".agv-sim.lock").write_text("999999999")  # no such process: a stale lock
    assert main(["run", "--trials", "1", "--out", str(out), "--quiet", "--no-scan"]) == 0
    assert len(list(out.glob("*.bag"))) == 2 and not (out / ".agv-sim.lock").exists()


def _messages(path: Path, topic: str) -> list:
    with AnyReader([path]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            return []
        return [(t, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages(conns)]


def _path_length_mm(path: Path) -> float:
    poses = np.array(
        [
            [m.pose.pose.position.x, m.pose.pose.position.y]
            for _, m in _messages(path, topics.GROUND_TRUTH)
        ]
    )
    return float(np.linalg.norm(np.diff(poses, axis=0), axis=1).sum() * 1000.0)


def test_every_kind_packs_the_bytes_rosbags_serialises() -> None:
    encoder = RosbagsEncoder()
    stamp = 1_234_567_890_123
    sensor = CONFIG.sim.sensor("pololu")
    samples = [
        *m.range_messages("pololu", stamp, [101.0, 202.0, 303.0, 404.0], sensor, 0.001),
        m.joint_state_message(stamp, [0.5, -1.5], [2.5, 2.6]),
        m.laser_message(stamp, np.linspace(150.0, 12000.0, 360), CONFIG.sim.laser),
        m.odometry_message(stamp, [1.0, -2.0, 0.1], 130.0, 0.02),
        m.scalar_message(topics.LEFT_PWM, stamp, -512.25),
        m.text_message(topics.PHASE, stamp, "docked ü"),
        m.telemetry_message(stamp, [float(v) for v in range(len(topics.TELEMETRY_FIELDS))]),
        m.clock_message(stamp),
    ]
    assert {s.kind for s in samples} == set(ros1wire.kinds())
    for msg in samples:
        assert ros1wire.serialize(msg) == encoder.serialize(msg), msg.kind
    with pytest.raises(ValueError, match="unknown message kind 'pose'"):
        ros1wire.serialize(topics.Message("/x", stamp, "pose", {}))


def test_the_fast_writer_writes_the_bag_rosbags_public_writer_writes(tmp_path: Path) -> None:
    """TrialBagWriter appends to rosbags' open chunk directly (nodes/bags/bagfile.py, for
    speed); rosbags is pinned in pyproject.toml, and this test pins what the fast path relies
    on: its bag is byte for byte the one rosbags' public Writer.write makes of the same
    messages (with chunks split, so chunk bookkeeping is covered too)."""
    from rosbags.rosbag1 import Writer

    stamp = 1_000_000_000
    sensor = CONFIG.sim.sensor("pololu")
    messages = []
    for k in range(400):  # > one chunk (rosbags' threshold is 1 MiB)
        t = stamp + k * 20_000_000
        messages += m.range_messages("pololu", t, [100.0 + k, 200.0, 300.0, 400.0], sensor)
        messages.append(m.laser_message(t, np.linspace(150.0, 12000.0, 360), CONFIG.sim.laser))
        messages.append(m.text_message(topics.PHASE, t, "approach"))
    fast = TrialBagWriter(tmp_path / "fast.bag")
    for msg in messages:
        fast.write(msg)
    fast.close()
    store = typestore()
    with Writer(tmp_path / "public.bag") as writer:
        connections = {}
        for msg in messages:
            if msg.topic not in connections:
                latching = 1 if msg.kind == "string" else None
                connections[msg.topic] = writer.add_connection(
                    msg.topic, topics.MSGTYPES[msg.kind], typestore=store, latching=latching
                )
            writer.write(connections[msg.topic], msg.stamp_ns, ros1wire.serialize(msg))
    assert (tmp_path / "fast.bag").read_bytes() == (tmp_path / "public.bag").read_bytes()


def test_odometry_reads_back_from_its_bytes() -> None:
    """The trial runner reads ground truth in place (ros1wire.read_odometry): the same
    stamp, pose and twist as rosbags' full deserialisation of those bytes."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    msg = m.odometry_message(1_234_567_890_123, [1234.5, -678.25, -0.3], 130.0, 0.02)
    raw = ros1wire.serialize(msg)
    got = ros1wire.read_odometry(raw)
    full = store.deserialize_ros1(raw, "nav_msgs/msg/Odometry")
    assert got.stamp_ns == full.header.stamp.sec * 10**9 + full.header.stamp.nanosec
    pose, twist = full.pose.pose, full.twist.twist
    assert (got.x_m, got.y_m) == (pose.position.x, pose.position.y) == (1.2345, -0.67825)
    assert (got.qz, got.qw) == (pose.orientation.z, pose.orientation.w)
    assert (got.v_m_s, got.w_rad_s) == (twist.linear.x, twist.angular.z) == (0.13, 0.02)


def test_lighter_bags_keep_every_kth_step_and_the_full_path(tmp_path: Path) -> None:
    out = tmp_path / "lean"
    args = ["run", "--wall", "straight", "--trials", "1", "--seed", "3", "--json", "--out"]
    assert main([*args, str(out), "--record-hz", "5", "--no-scan"]) == 0
    lean = out / "straight_00000.bag"
    telemetry = [t for t, _ in _messages(lean, topics.TELEMETRY)]
    assert np.allclose(np.diff(telemetry), 0.2e9)
    assert not _messages(lean, topics.SCAN)
    side = [t for t, _ in _messages(lean, topics.POLOLU_TOPIC.format(2))]
    assert np.diff(side).min() >= 0.19e9
    result = json.loads(_messages(lean, topics.RESULT)[0][1].data)
    assert _path_length_mm(lean) == pytest.approx(result["docking_distance_mm"], abs=1.0)


def test_record_hz_must_divide_the_control_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", "--trials", "1", "--out", str(tmp_path), "--record-hz", "7"]) == 2
    assert "--record-hz 7: must divide the control rate 50 Hz" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_bags_written_by_two_processes_match_one(tmp_path: Path) -> None:
    sets = sample_sweep(CONFIG, ["straight"], 4, seed=5)
    lean = RecordOptions(every=5, scan=False)
    one, _ = run_sweep(CONFIG, sets, out_dir=tmp_path / "one", record_batch=2, recording=lean)
    two_opts = RecordOptions(every=5, scan=False, jobs=2)
    two, _ = run_sweep(CONFIG, sets, out_dir=tmp_path / "two", record_batch=2, recording=two_opts)
    assert np.array_equal(one[0].docking_distance_mm, two[0].docking_distance_mm)
    for bag in sorted((tmp_path / "one").glob("*.bag")):
        assert bag.read_bytes() == (tmp_path / "two" / bag.name).read_bytes()


def test_a_jittered_loop_s_bags_keep_each_trial_s_own_clock(tmp_path: Path) -> None:
    """With steps of their own length (a ride replay's legacy loop) each trial's bag is
    stamped on its own clock: its telemetry rows every 13th step, not every 0.2 s, apart
    from the other trial's; its result is the headless run's, its path the one it drove."""
    from nodes.sim.settings import config_from_mapping

    steps = [0.002, 0.003, 0.008, 0.009, 0.0135, 0.014, 0.019, 0.024, 0.032, 0.04, 0.06]
    config = config_from_mapping(
        {
            "sim": {"control_rate_hz": 65.0, "loop_step_quantiles_s": steps},
            "controllers": {"legacy": {"monitor": {"enabled": False}}},
        }
    )
    sets = sample_sweep(config, ["straight"], 2, seed=6)
    headless, _ = run_sweep(config, sets, controller="legacy")
    lean = RecordOptions(every=13, scan=False)
    recorded, _ = run_sweep(config, sets, controller="legacy", out_dir=tmp_path, recording=lean)
    assert np.array_equal(headless[0].docking_distance_mm, recorded[0].docking_distance_mm)
    clocks = []
    for i in range(2):
        bag = tmp_path / f"straight_{i:05d}.bag"
        stamps = np.array([t for t, _ in _messages(bag, topics.TELEMETRY)], dtype=float)
        gaps = np.diff(stamps) / 1e9
        assert (gaps > 0).all() and gaps.std() > 0.01  # 13 drawn steps apart, not 0.2 s
        mean_step = np.mean([(a + b) / 2 for a, b in zip(steps, steps[1:])])  # (19.35 ms)
        assert gaps.mean() == pytest.approx(13 * mean_step, rel=0.15)
        clocks.append(stamps)
        result = json.loads(_messages(bag, topics.RESULT)[0][1].data)
        assert result["docking_distance_mm"] == pytest.approx(recorded[0].docking_distance_mm[i])
        assert _path_length_mm(bag) == pytest.approx(result["docking_distance_mm"], abs=1.0)
        side = [t for t, _ in _messages(bag, topics.POLOLU_TOPIC.format(2))]
        assert np.diff(side).min() > 0
    n = min(len(c) for c in clocks)
    assert not np.array_equal(clocks[0][1:n], clocks[1][1:n])
