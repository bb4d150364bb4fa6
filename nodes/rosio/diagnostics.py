"""The docking node's /diagnostics (Debian's diagnostic_updater; Python 3.8), once a second
(wall clock, so a stalled simulator clock cannot silence them), hardware id ``agv_docking``:

- ``range <topic>`` per Range topic the controller uses: messages per second (ROS time)
  since the last report and the age of the last one; WARN when older than ~stale_timeout_s,
  ERROR when the topic never delivered;
- ``wheel loop``: joint states' age and rate, the wheel node's PWM rate; ERROR when joint
  states are older than ~fault_timeout_s, WARN when no PWM came while docking;
- ``controller``: phase, the last fault's reason, docked; ERROR after a fault phase, WARN
  after another failure (timeout, wall lost, unaligned, collision).
"""

import math
import threading
import time
from typing import Any, Optional

import diagnostic_updater
import rospy
from diagnostic_msgs.msg import DiagnosticStatus

from nodes.control.docking import Phase

PERIOD_S = 1.0
FAULTS = (Phase.FAULT, Phase.SENSOR_FAULT, Phase.TRACKING_FAULT)
FAILURES = (Phase.TIMEOUT, Phase.WALL_LOST, Phase.UNALIGNED, Phase.COLLISION)


class Counter:
    """Messages counted between two reports (callbacks add, the report takes), per second of
    ROS time (sim time in a simulation: the rate the robot would see)."""

    def __init__(self) -> None:
        self.count = 0
        self.last_take: Optional[float] = None

    def add(self) -> None:
        self.count += 1

    def take_rate(self) -> float:
        now = rospy.get_rostime().to_sec()
        last, self.last_take = self.last_take, now
        count, self.count = self.count, 0
        if last is None or now <= last:  # the first report, or the clock went back
            return float("nan")
        return count / (now - last)


class Counters:
    """What the node's callbacks count (made before its subscriptions)."""

    def __init__(self) -> None:
        self.ranges = [Counter() for _ in range(4)]
        self.scans = Counter()
        self.joints = Counter()
        self.pwm = Counter()


class DockingDiagnostics:
    """Diagnostics of a DockingNode (``node``, whose ``counts`` its callbacks fill)."""

    def __init__(self, node: Any) -> None:
        self.node = node
        self.ranges = node.counts.ranges
        self.joints = node.counts.joints
        self.pwm = node.counts.pwm
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID("agv_docking")
        for channel, sub in enumerate(node.range_subs):
            self.updater.add(f"range {sub.resolved_name}", self._range_task(channel))
        if node.scan_sub is not None:
            self.updater.add(f"laser {node.scan_sub.resolved_name}", self._scan)
        self.updater.add("wheel loop", self._wheel_loop)
        self.updater.add("controller", self._controller)

    def start(self) -> None:
        threading.Thread(target=self._loop, name="diagnostics", daemon=True).start()

    def _loop(self) -> None:
        while not rospy.is_shutdown():
            self.updater.force_update()
            time.sleep(PERIOD_S)

    def _age(self, stamp: Optional[rospy.Time]) -> Optional[float]:
        if stamp is None:
            return None
        return max(0.0, (rospy.get_rostime() - stamp).to_sec())

    def _range_task(self, channel: int) -> Any:
        def task(stat: Any) -> Any:
            age = self._age(self.node.range_time[channel])
            stat.add("messages per second", f"{self.ranges[channel].take_rate():.1f}")
            stat.add("age of last reading s", "never" if age is None else f"{age:.3f}")
            stat.add("last reading mm", f"{float(self.node.latest[0, channel]):.1f}")
            limit = self.node.settings.stale_timeout_s
            if age is None:
                stat.summary(DiagnosticStatus.ERROR, "no reading yet")
            elif age > limit:
                stat.summary(DiagnosticStatus.WARN, f"stale: last reading {age:.2f} s ago")
            else:
                stat.summary(DiagnosticStatus.OK, "fresh")
            return stat

        return task

    def _scan(self, stat: Any) -> Any:
        node = self.node
        age = self._age(node.scan_time)
        side = node.source.walls.side[0] if node.source.walls is not None else [math.nan] * 2
        stat.add("scans per second", f"{node.counts.scans.take_rate():.1f}")
        stat.add("age of last scan s", "never" if age is None else f"{age:.3f}")
        stat.add("side wall distance mm, angle rad", f"{side[0]:.1f}, {side[1]:.4f}")
        if age is None:
            stat.summary(DiagnosticStatus.ERROR, "no scan yet")
        elif age > node.settings.stale_timeout_s:
            stat.summary(DiagnosticStatus.WARN, f"stale: last scan {age:.2f} s ago")
        elif not math.isfinite(side[0]):
            stat.summary(DiagnosticStatus.WARN, "no side wall in the last scan")
        else:
            stat.summary(DiagnosticStatus.OK, "wall found")
        return stat

    def _wheel_loop(self, stat: Any) -> Any:
        node = self.node
        age = self._age(node.wheels_time)
        pwm_rate = self.pwm.take_rate()
        stat.add("joint states per second", f"{self.joints.take_rate():.1f}")
        stat.add("age of last joint states s", "never" if age is None else f"{age:.3f}")
        stat.add("PWM messages per second", f"{pwm_rate:.1f}")
        stat.add("last PWM left, right", f"{node.pwm[0, 0]:.0f}, {node.pwm[0, 1]:.0f}")
        docking = bool(node.controller.active[0])
        if age is None:
            stat.summary(DiagnosticStatus.WARN, "no joint states yet")
        elif age > node.settings.fault_timeout_s:
            stat.summary(DiagnosticStatus.ERROR, f"no joint states for {age:.1f} s")
        elif docking and not pwm_rate > 0.0:
            stat.summary(DiagnosticStatus.WARN, "docking, but no PWM from the wheel node")
        else:
            stat.summary(DiagnosticStatus.OK, "running")
        return stat

    def _controller(self, stat: Any) -> Any:
        node = self.node
        phase = Phase(int(node.controller.phase[0]))
        stat.add("phase", phase.outcome)
        stat.add("docked", str(bool(node.docked)))
        stat.add("last fault", node.last_fault or "none")
        if phase in FAULTS:
            stat.summary(DiagnosticStatus.ERROR, f"{node.last_fault or phase.outcome}")
        elif phase in FAILURES:
            stat.summary(DiagnosticStatus.WARN, f"last docking ended {phase.outcome}")
        else:
            stat.summary(DiagnosticStatus.OK, phase.outcome)
        return stat
