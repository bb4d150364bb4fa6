"""Integration tests: the ROS nodes on a private roscore (marked ``ros``)."""

import contextlib
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader

from nodes.common import topics
from nodes.control.docking import Phase
from pipeline.launcher import RosMaster, echo_once

pytestmark = pytest.mark.ros


def _campaign(ros: RosMaster, out: Path, wall: str, extra: tuple = ()) -> dict:
    argv = [
        "roslaunch",
        "agv_docking",
        "campaign.launch",
        f"out_dir:={out}",
        "trials:=1",
        f"wall:={wall}",
        "real_time_factor:=2",
        "seed:=0",
        # a node stalled on a loaded machine holds the loop up to 1 s before it steps on
        # without it (and leaves its headless twin)
        "lockstep_timeout_s:=1",
        *extra,
    ]
    done = ros.run(argv, timeout_s=240)
    assert done.returncode == 0, done.stdout[-3000:]
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("wall", ["straight", "L"])
def test_campaign_docks_and_writes_a_readable_bag(
    ros: RosMaster, tmp_path: Path, wall: str
) -> None:
    out = tmp_path / "campaign"
    summary = _campaign(ros, out, wall)
    assert summary["docked"] == 1, summary["outcomes"]
    bag = out / f"{wall}_00000.bag"
    with AnyReader([bag]) as reader:
        present = {c.topic for c in reader.connections}
        conn = next(c for c in reader.connections if c.topic == topics.RESULT)
        _, _, raw = next(reader.messages(connections=[conn]))
        result = json.loads(reader.deserialize(raw, conn.msgtype).data)
    assert set(topics.all_topics()) <= present
    assert result["outcome"] == "docked"
    assert abs(result["distance_error_mm"]) < 10.0
    # a second run resumes: the finished trial is not redone, its result is reused
    before = bag.stat().st_mtime_ns
    again = _campaign(ros, out, wall)
    assert again["docked"] == 1
    assert bag.stat().st_mtime_ns == before


def _launch_single(ros: RosMaster, tmp_path: Path, *args: str):
    return ros.start(
        ["roslaunch", "agv_docking", "docking.launch", "real_time_factor:=2", *args],
        tmp_path / "launch.log",
    )


def _last_pwm(logs: list) -> list:
    """The last PWM value of each ``rostopic echo -p`` log (None before its first)."""
    return [rows[-1][1] if rows else None for rows in map(_pwm_log, logs)]


def _polled(probe: Any, done: Any, timeout_s: float, every_s: float = 0.2) -> Any:
    """Wait on state, not for a fixed time: ``probe()`` every ``every_s`` until ``done`` of
    its value, or ``timeout_s`` of wall time passed; the last value."""
    deadline = time.monotonic() + timeout_s
    value = probe()
    while not done(value) and time.monotonic() < deadline:
        time.sleep(every_s)
        value = probe()
    return value


def _wait_pwm_zero(logs: list, timeout_s: float = 30.0) -> None:
    """Until the last PWM of every ``rostopic echo -p`` log is 0 (or ``timeout_s`` passed),
    then one second more, in which it stays 0 (the caller asserts it)."""
    _polled(lambda: _last_pwm(logs), lambda last: all(v == 0.0 for v in last), timeout_s)
    time.sleep(1.0)


def _pwm_after_sigint(ros: RosMaster, tmp_path: Path, victim: str) -> list:
    """Once a docking drives both wheels, SIGINT node ``victim``; the (sim receipt time, PWM)
    rows of both PWM topics, taken once both read 0 (or 30 s passed) and a second more."""
    logs = [tmp_path / f"pwm{i}.log" for i in range(2)]
    echo = [
        ros.start(["rostopic", "echo", "-p", t], log)
        for t, log in zip((topics.LEFT_PWM, topics.RIGHT_PWM), logs)
    ]

    # once the node has registered, and both wheels are driven (not before the docking, nor
    # after it)
    info = _polled(
        lambda: ros.run(["rosnode", "info", victim], timeout_s=60).stdout,
        lambda text: "Pid: " in text,
        60.0,
        0.0,
    )
    node_pid = int(info.split("Pid: ")[1].split()[0])
    moving = _polled(lambda: _last_pwm(logs), all, 60.0, 0.05)
    assert all(moving), f"the wheels were not driven before the SIGINT: {moving}"
    os.kill(node_pid, signal.SIGINT)
    # roslaunch's teardown, and with the docking node gone the lockstep simulator's slow
    # steps, take a second or more on a loaded machine
    _wait_pwm_zero(logs)
    for proc in echo:
        ros.stop(proc)
    return [_pwm_log(log) for log in logs]


@pytest.mark.parametrize("victim", ["/wheel_controller_node", "/docking_node"])
def test_sigint_in_docking_launch_leaves_pwm_zero(
    ros: RosMaster, tmp_path: Path, victim: str
) -> None:
    """Ctrl-C of one node of docking.launch mid-docking: its nodes are ``required``, so the
    launch ends them all, and the wheel node's shutdown hook sends PWM 0 last."""
    launch = _launch_single(ros, tmp_path)
    rows = _pwm_after_sigint(ros, tmp_path, victim)
    ros.stop(launch)
    assert [wheel[-1][1] for wheel in rows] == [0.0, 0.0], [wheel[-5:] for wheel in rows]
    log = (tmp_path / "launch.log").read_text()
    assert log.count("docking-distance prediction off (no ~model_path)") == 1


def test_sigint_to_the_docking_node_alone_leaves_pwm_zero(ros: RosMaster, tmp_path: Path) -> None:
    """SIGINT to the docking node mid-docking, the wheel node living on (nodes started one by
    one): in lockstep it answers only stamped setpoints, so the docking node's last zero
    setpoints are not what stops it; its setpoints go stale (~stale_timeout_s, 0.2 s of sim
    time) and from then on it sends PWM 0, within 0.3 s (sim) of the last PWM it drove."""
    wheels = _start_loop(ros, tmp_path)
    rows = _pwm_after_sigint(ros, tmp_path, "/docking_node")
    assert wheels.poll() is None, "the wheel node died with the docking node"
    for wheel in rows:
        assert wheel[-1][1] == 0.0, wheel[-5:]
        driven_s = max(t for t, v in wheel if v != 0.0)
        stopped_s = min(t for t, v in wheel if v == 0.0 and t >= driven_s)
        assert stopped_s - driven_s <= 0.3, (driven_s, stopped_s)
    assert _comes_to_rest(ros) < 0.005


# The phases of a docking under way: a test that needs "docking has started" waits for any of
# them, since a poll can miss a short phase (approach can end between two echoes).
ACTIVE_PHASES = tuple(p.outcome for p in Phase if not p.final and p != Phase.IDLE)


def _wait_phase(ros: RosMaster, wanted: "str | tuple", timeout_s: float) -> str:
    return _wait_for(ros, topics.PHASE, wanted, timeout_s)


def _wait_docking(ros: RosMaster, timeout_s: float) -> str:
    """The phase once a docking is under way (any active phase), or the last one seen."""
    return _wait_phase(ros, ACTIVE_PHASES, timeout_s)


def _wait_for(ros: RosMaster, topic: str, wanted: "str | tuple", timeout_s: float) -> str:
    """The first message of latched ``topic`` that contains ``wanted`` (or one of a tuple of
    them) within ``timeout_s``; else the last message seen."""
    choices = (wanted,) if isinstance(wanted, str) else wanted
    deadline = time.monotonic() + timeout_s
    while True:
        text = ""
        with contextlib.suppress(subprocess.TimeoutExpired):  # not published yet
            text = echo_once(ros, topic, timeout_s=5) or ""
        if any(w in text for w in choices) or time.monotonic() > deadline:
            return text
        time.sleep(0.2)


def _is_docking(phase_text: str) -> bool:
    return any(f'"{p}"' in phase_text or f"data: {p}" in phase_text for p in ACTIVE_PHASES)


def test_start_while_docking_is_refused(ros: RosMaster, tmp_path: Path) -> None:
    """A second ~start during a docking is refused with a message naming the phase it is in,
    and the docking goes on. The docking may move on from approach before the call arrives, so
    the refusal names any active phase (waiting on state, not on one moment of it)."""
    launch = _launch_single(ros, tmp_path)
    assert _is_docking(_wait_docking(ros, 30))
    answer = ros.run(["rosservice", "call", topics.DOCKING_START]).stdout
    assert "success: False" in answer
    named = re.search(r"already docking \(phase (\w+)\); call ~cancel first", answer)
    assert named, answer
    assert named.group(1) in ACTIVE_PHASES, answer
    assert "docked" in _wait_phase(ros, "docked", 60)
    ros.stop(launch)


def test_bad_param_is_fatal_and_named(ros: RosMaster, tmp_path: Path) -> None:
    done = ros.run(
        ["rosrun", "agv_docking", "docking_node.py", "_wall:=U", "__name:=bad_docking"],
        timeout_s=60,
    )
    assert done.returncode != 0
    assert "~wall" in done.stdout + done.stderr


@pytest.mark.parametrize("noise", [False, True])
def test_ros_and_headless_drivers_agree(ros: RosMaster, tmp_path: Path, noise: bool) -> None:
    """Same trials (seed 0) through the ROS nodes and the headless engine. Sensor noise off
    (the issue's check): per trial the docking distance within 3 % and the final distance and
    front errors within 5 mm. Default noise: the lockstep nodes draw the same noise and take
    the same steps, so per trial the docking distance agrees within 5 mm and the final errors
    within 3 mm (measured: at most 0.13 mm in 5 runs; a one-step-stale reading in the ROS loop
    changes a noisy straight docking by hundreds of mm)."""
    from nodes.sim.settings import AgvConfig
    from nodes.simrun.sweep import run_sweep, sample_sweep

    out = tmp_path / "parity"
    argv = [
        "roslaunch",
        "agv_docking",
        "campaign.launch",
        f"out_dir:={out}",
        "trials:=2",
        "wall:=both",
        "real_time_factor:=20",
        "seed:=0",
        f"noise:={str(noise).lower()}",
        "lockstep_timeout_s:=1",
    ]
    done = ros.run(argv, timeout_s=400)
    assert done.returncode == 0, done.stdout[-3000:]
    config = AgvConfig()
    headless, _ = run_sweep(config, sample_sweep(config, ["straight", "L"], 2, 0), noise=noise)
    errors_mm = 3.0 if noise else 5.0
    for res in headless:
        for i in range(len(res.outcome)):
            with AnyReader([out / f"{res.trials.wall}_{i:05d}.bag"]) as reader:
                conn = next(c for c in reader.connections if c.topic == topics.RESULT)
                _, _, raw = next(reader.messages(connections=[conn]))
                ros_result = json.loads(reader.deserialize(raw, conn.msgtype).data)
            name = f"{res.trials.wall} trial {i}"
            assert ros_result["outcome"] == res.outcome[i] == "docked", name
            distance = res.docking_distance_mm[i]
            if noise:
                assert abs(ros_result["docking_distance_mm"] - distance) <= 5.0, name
            else:
                assert ros_result["docking_distance_mm"] == pytest.approx(distance, rel=0.03), name
            assert abs(ros_result["distance_error_mm"] - res.distance_error_mm[i]) < errors_mm, name
            if res.trials.wall == "L":
                assert abs(ros_result["front_error_mm"] - res.front_error_mm[i]) < errors_mm, name


# (the campaign seed of each: one whose six trials mostly dock on that profile)
@pytest.mark.parametrize(("name", "seed"), [("vc200.yaml", 2), ("vc200-identified.yaml", 0)])
def test_ros_and_headless_agree_on_a_profile_that_draws_its_motors(
    ros: RosMaster, tmp_path: Path, name: str, seed: int
) -> None:
    """config/robots/vc200.yaml draws each trial's motors and its wheel loops hold integrals,
    search dead zones and rein in runaways: the ROS wheel node starts afresh at each
    simulator reset (/sim/reset_done), as the engine's at each trial, so the trials agree one
    by one (before, the node carried the last trial's integral into the next: 3 of these 6
    ended in a tracking_fault that docks headless); vc200-identified.yaml's motors coast and
    its wheel loops brake them at a stop, and its tune trims the heading at rest (Phase.TRIM),
    through the nodes as headless (its speed noise off: the trials this checks must mostly
    dock headless, and with it a few do not)."""
    from nodes.sim.settings import load_config
    from nodes.simrun.sweep import run_sweep, sample_sweep

    profile = Path(__file__).resolve().parent.parent / "config" / "robots" / name
    if name == "vc200-identified.yaml":
        calm = tmp_path / "calm.yaml"
        calm.write_text(f"base: {profile}\nsim:\n  robot:\n    speed_noise_rad_s: 0.0\n")
        profile = calm
    out = tmp_path / "profile"
    argv = [
        "roslaunch",
        "agv_docking",
        "campaign.launch",
        f"out_dir:={out}",
        "trials:=6",
        "wall:=straight",
        "real_time_factor:=20",
        f"seed:={seed}",
        "lockstep_timeout_s:=1",
        f"config:={profile}",
    ]
    done = ros.run(argv, timeout_s=400)
    assert done.returncode == 0, done.stdout[-3000:]
    config = load_config(profile)
    (res,), _ = run_sweep(config, sample_sweep(config, ["straight"], 6, seed), noise=True)
    assert res.outcome.count("docked") >= 4  # the trials this checks mostly dock
    for i in range(6):
        with AnyReader([out / f"straight_{i:05d}.bag"]) as reader:
            conn = next(c for c in reader.connections if c.topic == topics.RESULT)
            _, _, raw = next(reader.messages(connections=[conn]))
            ros_result = json.loads(reader.deserialize(raw, conn.msgtype).data)
        assert ros_result["outcome"] == res.outcome[i], f"trial {i}"
        distance = ros_result["docking_distance_mm"]
        assert abs(distance - res.docking_distance_mm[i]) <= 5.0, f"trial {i}"


RELAY = """
import sys, time, rospy
from sensor_msgs.msg import Range
rospy.init_node("relay")
pub = rospy.Publisher("/relay/scan_2", Range, queue_size=10)
rospy.Subscriber("/mega_driver/pololu/scan_2", Range, pub.publish)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and not rospy.is_shutdown():
    time.sleep(0.05)
"""

FREEZER = """
import os, sys, rospy
from sensor_msgs.msg import Range
rospy.init_node("freezer")
pub = rospy.Publisher("/relay/scan_2", Range, queue_size=10)
frozen = []
def relay(msg):
    if not frozen and os.path.exists(sys.argv[1]):
        frozen.append(msg.range)
        print("frozen at", msg.range, flush=True)
    if frozen:
        msg.range = frozen[0]  # the driver's stamps and rate go on; its value is stuck
    pub.publish(msg)
rospy.Subscriber("/mega_driver/pololu/scan_2", Range, relay)
rospy.spin()
"""


def _start_loop(
    ros: RosMaster,
    tmp_path: Path,
    *docking_args: str,
    autostart: bool = True,
    sim_args: tuple = ("_real_time_factor:=2",),
) -> Any:
    """The three loop nodes started one by one (not docking.launch, whose nodes are
    ``required``: one that dies ends them all), in lockstep under sim time, the robot 700 mm
    from the wall; the docking node autostarts at 300 mm (or waits for a start). Returns the
    wheel node's process."""
    assert ros.run(["rosparam", "set", "/use_sim_time", "true"]).returncode == 0
    sim_args = (*sim_args, "_initial_distance_mm:=700")
    ros.start(["rosrun", "agv_docking", "sim_node.py", *sim_args], tmp_path / "sim.log")
    wheels = ros.start(
        ["rosrun", "agv_docking", "wheel_controller_node.py", "_lockstep:=true"],
        tmp_path / "wheels.log",
    )
    dock_args = [f"_autostart:={str(autostart).lower()}", "_lockstep:=true"]
    dock_args.append("_distance_setpoint_mm:=300")
    ros.start(
        ["rosrun", "agv_docking", "docking_node.py", *dock_args, *docking_args],
        tmp_path / "docking.log",
    )
    return wheels


def _telemetry(bag: Path) -> Any:
    """A bag's /docking/telemetry rows from the first step of an approach on."""
    import numpy as np

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topics.TELEMETRY]
        rows = np.array(
            [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(conns)]
        )
    phase = rows[:, topics.TELEMETRY_FIELDS.index("phase_code")]
    return rows[int(np.argmax(phase == 1)) :]


def test_a_stalled_wheel_node_leaves_the_loop_in_step(ros: RosMaster, tmp_path: Path) -> None:
    """The wheel node stalls (SIGSTOP, 0.5 s wall) while the robot waits for its docking: the
    simulator steps on without answers, and the PWM pairs the wheel node sends when it
    resumes answer steps that are gone. The stamped answers (/sim/step_answer) keep the loop in
    step all the same: the docking that follows is the headless engine's, step for step (on
    PWM pairs alone it ran a step out of phase from then on, and a noisy straight docking
    ended up to 27 mm elsewhere)."""
    import numpy as np

    noise_off = ("_real_time_factor:=10", "_noise:=false")
    wheels = _start_loop(ros, tmp_path, autostart=False, sim_args=noise_off)
    assert "True" in _wait_for(ros, topics.SENSORS_READY, "True", 60)
    record = ros.start(
        ["rosbag", "record", "-O", str(tmp_path / "ros.bag"), topics.TELEMETRY],
        tmp_path / "record.log",
    )
    time.sleep(2.0)  # (the recorder's subscription connects)
    os.killpg(wheels.pid, signal.SIGSTOP)
    time.sleep(0.5)
    os.killpg(wheels.pid, signal.SIGCONT)
    time.sleep(0.5)
    answer = ros.run(["rosservice", "call", topics.DOCKING_START], timeout_s=30).stdout
    assert "success: True" in answer, answer
    assert "docked" in _wait_phase(ros, "docked", 60)
    ros.stop(record)
    assert "no PWM pair within" in (tmp_path / "sim.log").read_text()  # it did step on
    row = "wall_type,distance_from_wall,rotation_angle,base_speed,distance_setpoint,trial"
    (tmp_path / "trial.csv").write_text(f"{row}\nstraight,700,0,2.5,300,t0\n")
    headless = tmp_path / "headless"
    argv = ["agv-sim", "run", "--trials-file", str(tmp_path / "trial.csv"), "--no-noise"]
    done = ros.run([*argv, "--quiet", "--out", str(headless)], timeout_s=120)
    assert done.returncode == 0, done.stderr
    ours, theirs = _telemetry(tmp_path / "ros.bag"), _telemetry(next(headless.glob("*.bag")))
    assert len(ours) >= len(theirs) > 100
    np.testing.assert_allclose(ours[: len(theirs)], theirs, atol=1e-6, equal_nan=True)


STEP_DRIVER = """
import json, sys, time, rospy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from nodes.common import topics
rospy.init_node("step_driver")
names = list(topics.JOINT_NAMES)
joints = rospy.Publisher(topics.JOINT_STATES, JointState, queue_size=50)
stamped = rospy.Publisher(topics.STEP_SETPOINTS, JointState, queue_size=50)
plain = [rospy.Publisher(t, Float64, queue_size=50)
         for t in (topics.LEFT_SETPOINT, topics.RIGHT_SETPOINT)]
answers = {}
sub = rospy.Subscriber(topics.STEP_ANSWER, JointState,
                       lambda m: answers.setdefault(m.header.stamp.to_nsec(), list(m.effort)))
end = time.monotonic() + 20
while time.monotonic() < end and not (
    sub.get_num_connections() and all(p.get_num_connections() for p in [joints, stamped, *plain])
):
    time.sleep(0.05)
time.sleep(0.5)
t0 = rospy.Time.now()
for k, (setpoints, speeds, stray) in enumerate(json.loads(sys.argv[1])):
    stamp = t0 + rospy.Duration.from_sec(0.02 * k)
    for wheel, value in stray:  # a stray plain setpoint between two steps
        plain[wheel].publish(Float64(value))
    joints.publish(JointState(header=Header(stamp=stamp), name=names, velocity=speeds))
    for wheel in (0, 1):
        plain[wheel].publish(Float64(setpoints[wheel]))
    stamped.publish(JointState(header=Header(stamp=stamp), name=names, velocity=setpoints))
    end = time.monotonic() + 5
    while stamp.to_nsec() not in answers and time.monotonic() < end:
        time.sleep(0.002)
print(json.dumps([answers.get((t0 + rospy.Duration.from_sec(0.02 * k)).to_nsec())
                  for k in range(len(json.loads(sys.argv[1])))]))
"""


def test_the_wheel_node_answers_each_step_from_its_stamped_setpoints(
    ros: RosMaster, tmp_path: Path
) -> None:
    """In lockstep the wheel node answers each step with the PWM of the setpoints stamped with
    that step (/docking/step_setpoints) and the step's joint states, whatever comes on the
    plain setpoint topics in between: a stray plain setpoint on one wheel (which, paired with
    the next step's, used to leave the wheel node a step behind) changes none of the answers,
    which are the wheel loops' own PWM, step for step."""
    import sys

    import numpy as np

    from nodes.control.wheels import WheelPair
    from nodes.sim.settings import AgvConfig

    ros.start(
        ["rosrun", "agv_docking", "wheel_controller_node.py", "_lockstep:=true"]
        + ["_stale_timeout_s:=10", "_lockstep_timeout_s:=2"],
        tmp_path / "wheels.log",
    )
    rng = np.random.default_rng(3)
    steps = [
        (
            [round(float(v), 3) for v in rng.uniform(1.0, 4.0, 2)],
            [round(float(v), 3) for v in rng.uniform(0.0, 3.0, 2)],
            [[1, 0.0]] if k in (3, 5) else [[0, -3.0]] if k == 8 else [],
        )
        for k in range(12)
    ]
    done = ros.run([sys.executable, "-c", STEP_DRIVER, json.dumps(steps)], timeout_s=120)
    assert done.returncode == 0, done.stderr[-3000:]
    answers = json.loads(done.stdout.strip().splitlines()[-1])
    assert all(a is not None for a in answers), answers
    loops = WheelPair(AgvConfig().wheel_loops("default"), 1)
    expected = [
        loops.compute_pwm(np.array([sp]), np.array([speeds]), 0.02)[0] for sp, speeds, _ in steps
    ]
    np.testing.assert_allclose(np.array(answers), np.array(expected), atol=1e-9)


def _fault_time_s(log: Path, phase: str) -> float:
    """Sim time of the docking node's log line that names ``phase`` as the fault."""
    for line in log.read_text().splitlines():
        if f"docking_node: {phase}:" in line:
            return float(line.split("]")[1].split(",")[1])  # [ERROR] [wall, sim]: ...
    raise AssertionError(f"no {phase} in {log}:\n{log.read_text()[-2000:]}")


def _pwm_log(path: Path) -> list:
    """(sim receipt time [s], PWM) rows of a ``rostopic echo -p`` log."""
    rows = []
    for line in path.read_text().splitlines():
        if line and line[0].isdigit():
            stamp, value = line.split(",")[:2]
            rows.append((int(stamp) / 1e9, float(value)))
    return rows


def _speed_m_s(ros: RosMaster) -> float:
    odom = echo_once(ros, topics.GROUND_TRUTH) or ""
    return float(odom.split("linear:")[1].split("x:")[1].split()[0])


def _comes_to_rest(ros: RosMaster, timeout_s: float = 30.0) -> float:
    """The robot's ground-truth speed [m/s] once below 5 mm/s, or the last one seen after
    ``timeout_s`` of wall time (waits on state: with a node gone the lockstep simulator steps
    only every lockstep_timeout_s, so a second of wall time can be 0.2 s of sim time)."""
    speed: float = _polled(lambda: abs(_speed_m_s(ros)), lambda v: v < 0.005, timeout_s)
    return speed


def test_remapped_sensor_that_stops_publishing_stops_the_robot(
    ros: RosMaster, tmp_path: Path
) -> None:
    """The docking node reads side sensor 2 through a remapped topic fed by a relay; when the
    relay stops, the docking ends with sensor_fault and the robot comes to rest."""
    import sys

    ros.start([sys.executable, "-c", RELAY, "6.0"], tmp_path / "relay.log")
    _start_loop(ros, tmp_path, "/mega_driver/pololu/scan_2:=/relay/scan_2")
    assert "sensor_fault" in _wait_phase(ros, "sensor_fault", 60), (
        tmp_path / "docking.log"
    ).read_text()[-2000:]
    log = (tmp_path / "docking.log").read_text()
    assert "phase approach" in log  # it did dock on the remapped topic before the loss
    assert _comes_to_rest(ros) < 0.005


def test_kill_9_of_the_wheel_node_ends_in_tracking_fault(ros: RosMaster, tmp_path: Path) -> None:
    """kill -9 of the wheel node mid-docking: its PWM stops; the docking node's monitor ends
    the docking in tracking_fault within 0.3 s (sim) of the last PWM, latches motor_stop, and
    the simulator's motor driver (command timeout) brings the robot to rest."""
    wheels = _start_loop(ros, tmp_path)
    pwm = ros.start(["rostopic", "echo", "-p", topics.LEFT_PWM], tmp_path / "pwm.log")
    assert _is_docking(_wait_docking(ros, 60))
    time.sleep(1.0)
    os.killpg(wheels.pid, signal.SIGKILL)
    assert "tracking_fault" in _wait_phase(ros, "tracking_fault", 30)
    fault_s = _fault_time_s(tmp_path / "docking.log", "tracking_fault")
    ros.stop(pwm)
    last_pwm_s = _pwm_log(tmp_path / "pwm.log")[-1][0]
    assert 0.0 <= fault_s - last_pwm_s <= 0.3, (last_pwm_s, fault_s)
    assert "data: True" in (echo_once(ros, topics.MOTOR_STOP) or "")
    assert _comes_to_rest(ros) < 0.005


def test_frozen_side_topic_ends_in_sensor_fault_with_pwm_0(ros: RosMaster, tmp_path: Path) -> None:
    """A side sensor that keeps publishing its last value (a frozen driver, fresh stamps)
    while the robot drives toward the wall: the readings-vs-odometry check ends the docking
    in sensor_fault, and the wheel node's PWM is 0 within 0.3 s (sim) of it and stays 0."""
    import sys

    freeze = tmp_path / "freeze"
    ros.start([sys.executable, "-c", FREEZER, str(freeze)], tmp_path / "relay.log")
    _start_loop(ros, tmp_path, "/mega_driver/pololu/scan_2:=/relay/scan_2")
    pwm = ros.start(["rostopic", "echo", "-p", topics.LEFT_PWM], tmp_path / "pwm.log")
    assert _is_docking(_wait_docking(ros, 60))
    freeze.touch()
    assert "sensor_fault" in _wait_phase(ros, "sensor_fault", 60), (
        tmp_path / "docking.log"
    ).read_text()[-2000:]
    fault_s = _fault_time_s(tmp_path / "docking.log", "sensor_fault")
    time.sleep(1.0)
    ros.stop(pwm)
    after = [(t, v) for t, v in _pwm_log(tmp_path / "pwm.log") if t >= fault_s]
    assert after, "no PWM after the fault"
    # in the order received: receipt stamps are the sim clock's, and the last PWM before the
    # stop can arrive in the same clock tick as the first 0 (a full run of the suite: 484.95,
    # then 0.0, both at 3.58 s)
    first = next(k for k, (_, v) in enumerate(after) if v == 0.0)
    assert after[first][0] - fault_s <= 0.3
    assert all(v == 0.0 for _, v in after[first:]), after[first : first + 20]
    assert "frozen at" in (tmp_path / "relay.log").read_text()


LEGACY_STYLE = """
import rospy
from sensor_msgs.msg import JointState, Range
from std_msgs.msg import Float64
rospy.init_node("legacy_style_controller")
seen = {}
rospy.Subscriber("/mega_driver/pololu/scan_2", Range, lambda m: seen.update(side=m.range))
rospy.Subscriber("/joint_states", JointState, lambda m: seen.update(speed=m.velocity[0]))
left = rospy.Publisher("left_velocity/command", Float64, queue_size=1)
right = rospy.Publisher("right_velocity/command", Float64, queue_size=1)
rate = rospy.Rate(10)  # its own loop in ROS time, not one command per /joint_states
while not rospy.is_shutdown():
    if "side" in seen and "speed" in seen:
        print("side", seen["side"], "speed", seen["speed"], flush=True)
        left.publish(Float64(700.0))
        right.publish(Float64(700.0))
    rate.sleep()
"""


def test_a_legacy_style_controller_drives_the_sim(ros: RosMaster, tmp_path: Path) -> None:
    """A controller of the original robot's kind (side Range in mm and /joint_states in, PWM
    out, at its own 10 Hz loop) drives sim_node unchanged; with ~lockstep false the simulator
    keeps its own pace instead of waiting for a PWM pair per step."""
    import sys

    assert ros.run(["rosparam", "set", "/use_sim_time", "true"]).returncode == 0
    ros.start(
        ["rosrun", "agv_docking", "sim_node.py", "_lockstep:=false", "_real_time_factor:=2"],
        tmp_path / "sim.log",
    )
    ros.start([sys.executable, "-c", LEGACY_STYLE], tmp_path / "legacy.log")
    deadline = time.monotonic() + 60
    x_m = 0.0
    while time.monotonic() < deadline and x_m < 0.2:
        odom = echo_once(ros, topics.GROUND_TRUTH) or ""
        if "position:" in odom:
            x_m = float(odom.split("position:")[1].split("x:")[1].split()[0])
        time.sleep(0.5)
    assert x_m >= 0.2, (tmp_path / "legacy.log").read_text()[-1000:]
    side_mm = float((tmp_path / "legacy.log").read_text().split("side")[1].split()[0])
    # the default start: axle 500 mm from the wall, the side sensor 150 mm nearer; in mm
    assert 300.0 < side_mm < 400.0


def test_a_start_waits_for_a_wheel_controller(ros: RosMaster, tmp_path: Path) -> None:
    """A docking begun before any wheel controller subscribes to the setpoints commands wheels
    nobody drives, and ends in tracking_fault 0.12 s later (a loaded CI machine connected the
    wheel node late once). ~start waits for one and, after 2 s, is refused with the topic's
    name; autostart waits until one subscribes, then docks."""
    assert ros.run(["rosparam", "set", "/use_sim_time", "true"]).returncode == 0
    sim = ["rosrun", "agv_docking", "sim_node.py", "_real_time_factor:=2"]
    ros.start([*sim, "_initial_distance_mm:=700"], tmp_path / "sim.log")
    dock = ["_autostart:=true", "_lockstep:=true", "_distance_setpoint_mm:=300"]
    ros.start(["rosrun", "agv_docking", "docking_node.py", *dock], tmp_path / "docking.log")
    assert "True" in _wait_for(ros, topics.SENSORS_READY, "True", 60)
    answer = ros.run(["rosservice", "call", topics.DOCKING_START], timeout_s=30).stdout
    wanted = f"no wheel controller subscribes to {topics.LEFT_SETPOINT}"
    assert "success: False" in answer and wanted in answer, answer
    log = (tmp_path / "docking.log").read_text()
    assert "autostart waits for a wheel controller" in log, log[-2000:]
    assert "idle" in (echo_once(ros, topics.PHASE) or "")
    ros.start(
        ["rosrun", "agv_docking", "wheel_controller_node.py", "_lockstep:=true"],
        tmp_path / "wheels.log",
    )
    assert "docked" in _wait_phase(ros, ("docked", "fault"), 120), (
        tmp_path / "docking.log"
    ).read_text()[-2000:]


def test_start_waits_for_every_range_topic_and_names_a_silent_one(
    ros: RosMaster, tmp_path: Path
) -> None:
    """A docking never starts on a channel that has not delivered a reading yet (at a
    campaign's start the master may not have connected every subscription): the start waits
    for it and, after 2 s, is refused with the topic's name."""
    assert ros.run(["rosparam", "set", "/use_sim_time", "true"]).returncode == 0
    ros.start(["rosrun", "agv_docking", "sim_node.py"], tmp_path / "sim.log")
    ros.start(
        ["rosrun", "agv_docking", "docking_node.py", "/mega_driver/pololu/scan_2:=/nowhere"],
        tmp_path / "docking.log",
    )
    assert echo_once(ros, topics.PHASE) is not None
    answer = ros.run(["rosservice", "call", "/docking_node/start"], timeout_s=30).stdout
    assert "success: False" in answer and "no reading yet from /nowhere within 2 s" in answer, (
        answer
    )
    # an unsafe goal is refused at once, naming the limit (the body would reach the wall)
    assert ros.run(["rosparam", "set", "/docking_node/distance_setpoint_mm", "100"]).returncode == 0
    answer = ros.run(["rosservice", "call", "/docking_node/start"], timeout_s=30).stdout
    assert "success: False" in answer and "below the safe minimum 180 mm" in answer, answer
    phase = echo_once(ros, topics.PHASE) or ""
    assert "idle" in phase, phase


def test_interrupted_campaign_keeps_finished_bags_and_no_half_bag(
    ros: RosMaster, tmp_path: Path
) -> None:
    out = tmp_path / "cut"

    def campaign(trials: int, log: str) -> Any:
        argv = ["roslaunch", "agv_docking", "campaign.launch", f"out_dir:={out}"]
        argv += [f"trials:={trials}", "wall:=straight", "real_time_factor:=4"]
        return ros.start(argv, tmp_path / log)

    # 30 trials: however slowly roslaunch shuts its nodes down, this campaign cannot end
    launch = campaign(30, "campaign.log")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (out / "straight_00000.bag").exists():
        time.sleep(0.2)
    time.sleep(1.0)  # well inside the second trial
    ros.stop(launch)
    bags = sorted(p.name for p in out.glob("*.bag"))
    assert bags and bags[0] == "straight_00000.bag" and len(bags) < 30
    assert not list(out.glob("*.part"))
    assert not (out / "summary.json").exists()  # an interrupted campaign has no summary
    for name in bags:
        with AnyReader([out / name]) as reader:
            assert any(c.topic == topics.RESULT for c in reader.connections), name
    # a damaged "finished" bag (0 bytes, as a full disk leaves) is redone on the rerun
    (out / "straight_00001.bag").write_bytes(b"")
    # a stale summary from an earlier campaign is never taken for this one's
    (out / "summary.json").write_text('{"trials": 99}')
    rerun = campaign(2, "rerun.log")
    # the runner is required: roslaunch ends when the campaign is done
    with contextlib.suppress(subprocess.TimeoutExpired):
        rerun.wait(timeout=240)
    ros.stop(rerun)
    assert json.loads((out / "summary.json").read_text())["trials"] == 2
    for name in ("straight_00000.bag", "straight_00001.bag"):
        with AnyReader([out / name]) as reader:
            assert any(c.topic == topics.RESULT for c in reader.connections), name
    assert "straight_00001.bag is damaged" in (tmp_path / "rerun.log").read_text()


def test_docking_node_predicts_and_refuses_a_too_long_docking(
    ros: RosMaster, tmp_path: Path
) -> None:
    """With ~model_path the start predicts the docking distance, publishes it, and is refused
    while the upper bound exceeds ~max_docking_distance_mm."""
    from model import checkpoint
    from model.config import TrainConfig
    from model.train import train
    from tests.test_model import synthetic_trials

    trained = train(synthetic_trials(120), TrainConfig.of(hidden=(8,), max_epochs=5, patience=5))
    checkpoint.save(tmp_path / "model", trained.net, {"features": trained.net.feature_names})
    model_ts = tmp_path / "model" / checkpoint.TORCHSCRIPT
    launch = _launch_single(
        ros, tmp_path, "autostart:=false", f"model_path:={model_ts}", "max_docking_distance_mm:=1"
    )
    call = ["rosservice", "call", "/docking_node/start"]
    deadline = time.monotonic() + 60
    answer = ""
    while time.monotonic() < deadline and "exceeds" not in answer:
        answer = ros.run(call, timeout_s=30).stdout
        time.sleep(0.5)
    assert "success: False" in answer and "exceeds ~max_docking_distance_mm" in answer, answer
    assert (
        ros.run(
            ["rosparam", "set", "/docking_node/max_docking_distance_mm", "1000000.0"]
        ).returncode
        == 0
    )
    answer = ros.run(call, timeout_s=30).stdout
    assert "success: True" in answer, answer
    predicted = echo_once(ros, "/docking/predicted_distance") or ""
    assert "low_mm,median_mm,high_mm" in predicted
    values = [float(v) for v in predicted.split("data:")[1].strip(" []\n-").split(",")[:3]]
    assert values[0] <= values[1] <= values[2]
    ros.stop(launch)
    assert "docking-distance prediction on" in (tmp_path / "launch.log").read_text()


@pytest.mark.parametrize("sensor, world", [("laser", "box"), ("fused", "gap")])
def test_laser_sources_through_ros_agree_with_headless(
    ros: RosMaster, tmp_path: Path, sensor: str, world: str
) -> None:
    """A laser source through the nodes (the docking node fits /scan, the simulator
    announces its scans in lockstep) docks as the headless engine does, trial for trial, in
    an imperfect world; the bags and the summary record the sensor and the world."""
    from nodes.sim.settings import AgvConfig, world_config
    from nodes.simrun.sweep import run_sweep, sample_sweep

    out = tmp_path / "laser"
    summary = _campaign(ros, out, "both", (f"sensor:={sensor}", f"world:={world}"))
    assert summary["docked"] == 2, summary["outcomes"]
    assert summary["sensor"] == sensor
    config = world_config(AgvConfig(), world)
    headless, _ = run_sweep(config, sample_sweep(config, ["straight", "L"], 1, 0), sensor=sensor)
    for res in headless:
        with AnyReader([out / f"{res.trials.wall}_00000.bag"]) as reader:
            found = {}
            for topic in (topics.RESULT, topics.METADATA):
                conn = next(c for c in reader.connections if c.topic == topic)
                _, _, raw = next(reader.messages(connections=[conn]))
                found[topic] = json.loads(reader.deserialize(raw, conn.msgtype).data)
        ros_result, meta = found[topics.RESULT], found[topics.METADATA]
        assert meta["sensor"] == sensor
        assert meta["config"]["sim"]["world"] == config_world(config)
        name = f"{res.trials.wall} ({sensor}, {world})"
        ours = {k: ros_result[k] for k in ("outcome", "docking_distance_mm", "distance_error_mm")}
        theirs = (res.outcome[0], res.docking_distance_mm[0], res.distance_error_mm[0])
        name = f"{name}: through ROS {ours}, headless {theirs}"
        assert ros_result["outcome"] == res.outcome[0] == "docked", name
        assert abs(ros_result["docking_distance_mm"] - res.docking_distance_mm[0]) <= 5.0, name
        assert abs(ros_result["distance_error_mm"] - res.distance_error_mm[0]) < 3.0, name


def config_world(config: Any) -> dict:
    from nodes.sim.settings import config_as_yaml_mapping

    return config_as_yaml_mapping(config)["sim"]["world"]
