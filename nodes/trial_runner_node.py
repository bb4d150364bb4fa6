#!/usr/bin/env python3
"""trial_runner_node: runs a docking campaign through the ROS nodes and records one bag a trial.

Trials are sampled exactly as ``agv-sim run`` samples them (~seed, ~wall, ~trials per wall
type). For each: set the sim_node and docking_node params, call /sim_node/reset, call
/docking_node/start, wait for a final phase (or ~trial_timeout_s of sim time), wait for the
robot to come to rest, write the bag. Bags are named and laid out like ``agv-sim run --out``
ones (plus /trial/metadata and /trial/result); a bag is written as NAME.bag.part and renamed
when complete, so an interrupted campaign resumes where it stopped and leaves no bag that
looks complete but is not. Stamped messages still in flight from before a trial's reset are
not recorded in its bag. The campaign ends with ``summary.json`` (the agv-sim summary).

Params
  ~out_dir (str, required)  ~trials (int, 10, per wall type)  ~seed (int, 0)
  ~wall (straight|L|both, both)  ~controller (default|legacy)  ~config (str, "")
  ~trial_timeout_s (float; default the larger of 120 and ~config's sim.max_time_s)
  ~noise (bool, true; recorded in the metadata)
  ~max_retries (int, 0): the docking node's ~max_retries in every trial (recorded)
  ~sensor (pololu|tfmini|laser|fused, pololu): the docking node's source (campaign.launch
      gives both the same; recorded)  ~world (str, ""): the simulator's world preset (the
      same; recorded in the config)
  ~idle_priority (bool, true): record at Linux SCHED_IDLE priority, so that recording only
      uses CPU time the simulator and controllers leave and never delays their loop
  ~cpus (str, ""): CPUs this node runs on ("1", "0,2", "1-3"); "" or "any" leaves it to
      the OS (campaign.launch: 1, beside the docking node)
Uses /sim_node/reset, /docking_node/start, /docking_node/cancel; reads every trial topic.
"""

import json
import math
import os
import struct
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

if __name__ == "__main__":
    from node_entry import fix_path  # type: ignore[import-not-found]

    fix_path(__file__)

import rosbag
import rospy
from std_msgs.msg import Bool, Int64MultiArray, String
from std_srvs.srv import Trigger

from nodes.bags.bagfile import PART_SUFFIX
from nodes.bags.ros1wire import read_odometry
from nodes.common import topics
from nodes.common.records import TrialResult
from nodes.control.docking import Phase
from nodes.control.kinematics import at_rest, wheel_speeds
from nodes.node_entry import idle_priority, private_getter, run
from nodes.rosio.campaign import observed_result, plan, remaining
from nodes.rosio.convert import ROSPY_TYPES, labelled_values
from nodes.rosio.sim_params import CampaignSettings, campaign_settings
from nodes.sim.engine import TrialResults
from nodes.sim.settings import resolve_noise
from nodes.sim.simulator import trial_rest_limit_s
from nodes.sim.summary import summarise
from nodes.simrun.recording import bag_name, run_metadata, trial_metadata

FINAL = {p.outcome for p in Phase if p.final}
RECORDED = {  # topic -> message kind (everything but metadata/result, which the runner writes)
    **{t: "range" for t in (*topics.range_topics("pololu"), *topics.range_topics("tfmini"))},
    topics.JOINT_STATES: "joint_state",
    topics.SCAN: "laser_scan",
    topics.GROUND_TRUTH: "odometry",
    topics.LEFT_PWM: "float64",
    topics.RIGHT_PWM: "float64",
    topics.LEFT_SETPOINT: "float64",
    topics.RIGHT_SETPOINT: "float64",
    topics.PHASE: "string",
    topics.TELEMETRY: "float64_array",
    topics.CLOCK: "clock",
}


STAMPED = {"range", "joint_state", "laser_scan", "odometry"}  # kinds whose first field is a Header


def header_stamp_ns(buff: bytes) -> int:
    """The header stamp of a serialised stamped message (seq, sec, nsec lead its bytes)."""
    sec, nsec = struct.unpack_from("<II", buff, 4)
    return sec * 1_000_000_000 + nsec


class TrialAborted(Exception):
    """The node shut down before this trial's bag was complete (it was removed)."""


class TrialRunner:
    """Runs a campaign's trials through the simulator and docking node, one bag each."""

    def __init__(self, settings: CampaignSettings) -> None:
        self.settings = settings
        if self.settings.idle_priority and not idle_priority():
            rospy.logwarn("trial_runner: no SCHED_IDLE on this OS; recording at normal priority")
        self.lock = threading.Lock()
        self.bag: Optional[rosbag.Bag] = None
        self.aborted = False  # shutdown began
        self.phase = ""
        self.collided = False
        self.odom: List[Any] = []
        self.seen: set = set()
        self.since_ns = 0  # messages stamped before the current trial's reset are not recorded
        # recorded as received, without deserialising; /clock is rospy's own typed subscription
        for topic, kind in RECORDED.items():
            msg_type = ROSPY_TYPES[kind] if topic == topics.CLOCK else rospy.AnyMsg
            rospy.Subscriber(topic, msg_type, self._record, callback_args=(topic, kind))
        rospy.Subscriber(topics.COLLISION, Bool, self._on_collision)
        self.resets: Dict[int, int] = {}  # reset_id -> the stamp its reset took effect at
        self.sensors_ready = False
        rospy.Subscriber(topics.RESET_DONE, Int64MultiArray, self._on_reset_done)
        rospy.Subscriber(topics.SENSORS_READY, Bool, self._on_sensors_ready)
        self.reset_count = 0
        self.metadata_pub = rospy.Publisher(topics.METADATA, String, queue_size=1, latch=True)
        self.result_pub = rospy.Publisher(topics.RESULT, String, queue_size=1, latch=True)
        rospy.on_shutdown(self._abort)
        for name in (topics.SIM_RESET, topics.DOCKING_START, topics.DOCKING_CANCEL):
            rospy.wait_for_service(name, timeout=60.0)
        self.reset = rospy.ServiceProxy(topics.SIM_RESET, Trigger)
        self.start = rospy.ServiceProxy(topics.DOCKING_START, Trigger)
        self.cancel = rospy.ServiceProxy(topics.DOCKING_CANCEL, Trigger)

    def _record(self, msg: Any, where: Any) -> None:
        topic, kind = where
        self.seen.add(topic)
        cls = ROSPY_TYPES[kind]
        buff = getattr(msg, "_buff", None)
        if topic == topics.PHASE:
            self.phase = cls().deserialize(buff).data
        elif topic == topics.GROUND_TRUTH and self.bag is not None:
            self.odom.append(read_odometry(buff))
        with self.lock:
            if self.bag is None:
                return
            if buff is not None and kind in STAMPED and header_stamp_ns(buff) < self.since_ns:
                return  # in flight from before the reset: the previous trial's pose or readings
            if buff is None:
                self.bag.write(topic, msg, rospy.get_rostime())
            else:
                raw = (cls._type, buff, cls._md5sum, cls)
                self.bag.write(topic, raw, rospy.get_rostime(), raw=True)

    def _on_collision(self, msg: Bool) -> None:
        self.collided = bool(msg.data)

    def _on_reset_done(self, msg: Int64MultiArray) -> None:
        done = labelled_values(msg, topics.RESET_FIELDS)
        if done is not None:
            self.resets[done["reset_id"]] = done["stamp_ns"]

    def _on_sensors_ready(self, msg: Bool) -> None:
        self.sensors_ready = bool(msg.data)

    def _finished(self, path: Path) -> Optional[TrialResult]:
        """A finished trial's result from its bag; a damaged bag is removed (it is this
        campaign's own, in its folder) so that the trial is redone."""
        try:
            return read_result(path)
        except Exception as err:  # noqa: BLE001 - rosbag raises many kinds on a damaged file
            rospy.logwarn("trial_runner: %s is damaged (%s): the trial is redone", path.name, err)
            path.unlink(missing_ok=True)
            return None

    def _reset_sim(self, timeout_s: float = 30.0) -> rospy.Time:
        """Reset the simulator; the stamp from which its messages show the robot after it
        (announced on /sim/reset_done under the id this call set)."""
        self.reset_count += 1
        # unique to this runner and call, within XML-RPC's 32-bit integers
        reset_id = (os.getpid() * 100_000 + self.reset_count) % (2**31 - 1)
        rospy.set_param("/sim_node/reset_id", reset_id)
        reply = self.reset()
        if not reply.success:
            raise RuntimeError(f"{topics.SIM_RESET} failed: {reply.message}")
        deadline = time.monotonic() + timeout_s
        while reset_id not in self.resets:
            if time.monotonic() > deadline or rospy.is_shutdown():
                raise RuntimeError(f"no {topics.RESET_DONE} for reset {reset_id}")
            time.sleep(0.002)
        return rospy.Time(nsecs=self.resets.pop(reset_id))

    def _abort(self) -> None:
        """Shutdown hook: the unfinished trial's bag is removed, and no new one is begun."""
        with self.lock:
            self.aborted = True
            if self.bag is not None:
                part = Path(self.bag.filename)
                self.bag.close()
                self.bag = None
                part.unlink(missing_ok=True)

    def _wait(self, condition: Any, timeout_s: float) -> bool:
        deadline = rospy.get_rostime() + rospy.Duration.from_sec(timeout_s)
        while not rospy.is_shutdown() and rospy.get_rostime() < deadline:
            if condition():
                return True
            time.sleep(0.005)
        return bool(condition())

    def _configure(self, trials: Any, i: int) -> None:
        rospy.set_param("/sim_node/initial_x_mm", float(trials.start_x_mm[i]))
        rospy.set_param("/sim_node/initial_distance_mm", float(trials.distance_mm[i]))
        rospy.set_param("/sim_node/initial_angle_rad", float(trials.angle_rad[i]))
        rospy.set_param("/sim_node/noise_seed", str(int(trials.seed[i])))
        rospy.set_param("/sim_node/wall", trials.wall)
        rospy.set_param("/docking_node/wall", trials.wall)
        rospy.set_param("/docking_node/controller", self.settings.controller)
        rospy.set_param("/docking_node/max_retries", self.settings.max_retries)
        rospy.set_param("/docking_node/distance_setpoint_mm", float(trials.distance_setpoint_mm[i]))
        rospy.set_param("/docking_node/base_speed_rad_s", float(trials.base_speed_rad_s[i]))
        if trials.wall == "L":
            rospy.set_param("/docking_node/front_setpoint_mm", float(trials.front_setpoint_mm[i]))

    def run_trial(self, trials: Any, i: int) -> TrialResult:
        s = self.settings
        path = s.out_dir / bag_name(trials.wall, int(trials.trial_id[i]))
        self._configure(trials, i)
        reset_at = self._reset_sim()
        self.since_ns = reset_at.to_nsec()
        self.collided = False
        resolved = resolve_noise(s.config, s.noise)
        meta = trial_metadata(
            trials,
            i,
            dict(
                run_metadata(resolved, s.controller, s.sensor, "ros"),
                campaign_seed=s.seed,
                max_retries=s.max_retries,
            ),
            s.config.sim.world,
        )
        part = path.with_name(path.name + PART_SUFFIX)
        with self.lock:
            if self.aborted:  # shut down between trials: begin no bag that nobody finishes
                raise TrialAborted(path.name)
            self.odom = []
            self.bag = rosbag.Bag(str(part), "w")
            self.phase = ""
            text = json.dumps(meta)
            self.bag.write(topics.METADATA, String(data=text), rospy.get_rostime())
        self.metadata_pub.publish(String(data=text))
        started = rospy.get_rostime()
        reply = self._start()
        if not reply.success:
            raise RuntimeError(f"/docking_node/start failed: {reply.message}")
        done = self._wait(lambda: self.phase in FINAL or self.collided, s.trial_timeout_s)
        ended = rospy.get_rostime()
        outcome = self.phase if self.phase in FINAL else "timeout"
        if self.collided:
            outcome = "collision"
        if not done or self.collided:
            self.cancel()
        self._settle(ended, trial_rest_limit_s(resolved.sim, int(trials.seed[i])))
        result = self._result(trials, i, outcome, (ended - started).to_sec(), reset_at)
        with self.lock:
            if self.bag is None:  # shut down during the trial: its bag is gone
                raise TrialAborted(path.name)
            text = json.dumps(result.to_json())
            self.bag.write(topics.RESULT, String(data=text), rospy.get_rostime())
            self.bag.close()
            self.bag = None
        part.replace(path)
        self.result_pub.publish(String(data=text))
        return result

    def _start(self, patience_s: float = 30.0) -> Any:
        """Call /docking_node/start once the docking node says that every Range topic has
        delivered a reading (/docking/sensors_ready; at a campaign's start the master may
        still be connecting its subscriptions), waiting for that ``patience_s`` (wall)."""
        deadline = time.monotonic() + patience_s
        while not self.sensors_ready and not rospy.is_shutdown():
            if time.monotonic() > deadline:
                rospy.logwarn("trial_runner: %s still false; starting anyway", topics.SENSORS_READY)
                break
            time.sleep(0.005)
        return self.start()

    def _at_rest(self, since: rospy.Time) -> bool:
        """The latest ground truth, stamped ``since`` or later, shows the robot at rest."""
        if not self.odom or self.odom[-1].stamp_ns < since.to_nsec():
            return False
        last, robot = self.odom[-1], self.settings.config.sim.robot
        wheels = wheel_speeds(
            last.v_m_s * 1000.0, last.w_rad_s, robot.wheel_radius_mm, robot.track_width_mm
        )
        return bool(at_rest(wheels))

    def _settle(self, ended: rospy.Time, rest_s: float, timeout_s: float = 30.0) -> None:
        """Wait until the ground truth from ``ended`` on shows the robot at rest, or covers
        ``rest_s`` more of sim time. Judged on the ground truth's own stamps, not on this
        node's clock: at idle priority its subscriber threads can lag the loop by many steps,
        and the trial's path must include every step up to the rest. ``timeout_s`` (wall)
        ends the wait if the ground truth stops."""
        limit = ended + rospy.Duration.from_sec(rest_s)
        deadline = time.monotonic() + timeout_s
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            if self._at_rest(ended) or (self.odom and self.odom[-1].stamp_ns >= limit.to_nsec()):
                return
            time.sleep(0.005)
        rospy.logwarn("trial_runner: no ground truth for %.0f s (wall) after the trial", timeout_s)

    def _result(
        self, trials: Any, i: int, outcome: str, time_s: float, since: rospy.Time
    ) -> TrialResult:
        # only ground truth stamped from the reset on: earlier messages still show the pose
        # from before it, and that jump is no part of the docking's path
        odom = [o for o in self.odom if o.stamp_ns >= since.to_nsec()]
        path = 0.0
        for a, b in zip(odom, odom[1:]):
            path += math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) * 1000.0
        pose = (0.0, -float(trials.distance_mm[i]), float(trials.angle_rad[i]))
        if odom:
            last = odom[-1]
            pose = (last.x_m * 1000.0, last.y_m * 1000.0, 2.0 * math.atan2(last.qz, last.qw))
        return observed_result(
            self.settings.config, trials, i, outcome, time_s, path, pose, self.collided
        )

    def _wait_for_loop(self, timeout_s: float = 60.0) -> None:
        """Before the first trial: every node of the loop is up and talking (PWM, setpoints,
        telemetry and joint states all flowing), so no trial starts on a half-connected graph."""
        needed = {
            topics.LEFT_PWM,
            topics.RIGHT_PWM,
            topics.TELEMETRY,
            topics.JOINT_STATES,
            topics.LEFT_SETPOINT,
        }
        deadline = time.monotonic() + timeout_s
        while not needed <= self.seen:
            if time.monotonic() > deadline or rospy.is_shutdown():
                raise RuntimeError(
                    f"no messages on {sorted(needed - self.seen)} after "
                    f"{timeout_s:.0f} s: are all nodes running?"
                )
            time.sleep(0.05)

    def spin(self) -> None:
        s = self.settings
        s.out_dir.mkdir(parents=True, exist_ok=True)
        # a summary left by an earlier campaign describes bags this one may redo: it goes now,
        # and a new one is written only when this campaign is complete
        (s.out_dir / "summary.json").unlink(missing_ok=True)
        self._wait_for_loop()
        sets = plan(s.config, s.wall, s.trials, s.seed)
        total = sum(len(t) for t in sets)
        done = 0
        all_results = []
        started = time.monotonic()
        sim_started = rospy.get_rostime()
        for trials in sets:
            todo = set(remaining(trials, s.out_dir))
            records = []
            for i in range(len(trials)):
                name = bag_name(trials.wall, int(trials.trial_id[i]))
                try:
                    result = self._finished(s.out_dir / name) if i not in todo else None
                    if result is None:
                        result = self.run_trial(trials, i)
                except TrialAborted:
                    rospy.loginfo("trial_runner: shut down during %s; its bag is removed", name)
                    return
                done += 1
                rospy.loginfo(
                    "trial_runner: [%d/%d] %s: %s in %.1f s",
                    done,
                    total,
                    name,
                    result.outcome,
                    result.docking_time_s or float("nan"),
                )
                records.append(result)
                if rospy.is_shutdown():
                    return
            all_results.append(TrialResults.from_records(trials, records))
        wall = time.monotonic() - started
        summary = summarise(all_results, wall)
        sim_seconds = (rospy.get_rostime() - sim_started).to_sec()
        summary.update(
            controller=s.controller,
            sensor=s.sensor,
            seed=s.seed,
            driver="ros",
            sim_seconds=sim_seconds,
            real_time_factor=sim_seconds / max(wall, 1e-9),
        )
        (s.out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        print(json.dumps(summary, indent=2))
        rospy.loginfo("trial_runner: campaign done, summary in %s", s.out_dir / "summary.json")


def read_result(path: Path) -> TrialResult:
    """The /trial/result of a finished trial bag."""
    with rosbag.Bag(str(path)) as bag:
        for _, msg, _ in bag.read_messages(topics=[topics.RESULT]):
            return TrialResult.from_json(json.loads(msg.data))
    raise RuntimeError(f"{path}: no {topics.RESULT} message")


def main() -> int:
    rospy.init_node("trial_runner")
    return run(lambda: TrialRunner(campaign_settings(private_getter())))


if __name__ == "__main__":
    sys.exit(main())
