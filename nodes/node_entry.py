"""Helpers shared by the rosrun executables (imports rospy lazily; Python 3.8 compatible)."""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Any, Callable


def fix_path(script: str) -> None:
    """Drop the script's own folder (nodes/) from sys.path so that a module there can never
    shadow a top-level module; the package itself comes from the venv."""
    here = os.path.dirname(os.path.abspath(script))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]
    root = os.path.dirname(here)
    if root not in sys.path:
        sys.path.append(root)
    # the action messages scripts/setup.sh generates (scripts/env.sh also puts them on
    # PYTHONPATH; a node started without it still finds them)
    devel = os.path.join(root, "devel", "lib", "python3", "dist-packages")
    if os.path.isdir(devel) and devel not in sys.path:
        sys.path.append(devel)


def run(build: Callable[[], Any]) -> int:
    """Build and spin a node; a bad parameter is one fatal log line and exit status 2."""
    import rospy

    from nodes.common.errors import DockingError
    from nodes.rosio.params import cpu_set

    try:
        _pin(cpu_set(private_getter()))
        node = build()
    except (DockingError, ValueError) as err:
        rospy.logfatal(f"{rospy.get_name()}: {err}")
        return 2
    with contextlib.suppress(rospy.ROSInterruptException):
        node.spin()
    return 0


def _pin(cpus: Any) -> None:
    """Apply ``~cpus`` (None: leave the threads where the OS puts them)."""
    import rospy

    if cpus is None:
        return
    used = pin_to_cpus(cpus)
    if used is None:
        rospy.logwarn(
            f"{rospy.get_name()}: ~cpus {sorted(cpus)}: none of them is available to this "
            f"process (it may use {sorted(os.sched_getaffinity(0))}); left unpinned"
        )
    else:
        rospy.logdebug(f"{rospy.get_name()}: running on CPUs {sorted(used)}")


def _threads() -> list:
    """The ids of this process's threads (Linux)."""
    return [int(tid) for tid in os.listdir("/proc/self/task")]


def pin_to_cpus(cpus: Any) -> Any:
    """Restrict every thread of this process (and so every thread they start later) to the
    CPUs in ``cpus`` this process may use. In a simulated campaign the nodes hand each step
    on to each other; pinned, the scheduler no longer moves them between CPUs, with the
    cold caches and cross-CPU wake-ups that costs (measured: real-time factor +20 % on two
    CPUs, see the README). Returns the set applied, or None where none of ``cpus`` is
    available or the OS has no affinity call (nothing changed then)."""
    if not hasattr(os, "sched_setaffinity") or not os.path.isdir("/proc/self/task"):
        return None
    usable = set(cpus) & set(os.sched_getaffinity(0))
    if not usable:
        return None
    for tid in _threads():
        with contextlib.suppress(OSError):  # a thread that has just ended
            os.sched_setaffinity(tid, usable)
    return usable


def publisher(topic: str, msg_class: Any, queue_size: Any, latch: bool = False) -> Any:
    """A rospy Publisher; ``queue_size`` None publishes synchronously (see ~queue_size in
    nodes.rosio.params), on purpose, so rospy's warning about a missing queue_size is muted."""
    import warnings

    import rospy

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SyntaxWarning)
        return rospy.Publisher(topic, msg_class, queue_size=queue_size, latch=latch)


def send_last(publishers: Any, value: float, repeats: int = 3, drain_s: float = 0.2) -> None:
    """Publish ``value`` as a final std_msgs/Float64 command on each of ``publishers`` (a
    shutdown hook), then wait ``drain_s`` of wall-clock time so that rospy's queued
    connections send it before the sockets close; sim time may have stopped by then."""
    import time

    from std_msgs.msg import Float64

    for _ in range(repeats):
        for pub in publishers:
            pub.publish(Float64(value))
    time.sleep(drain_s)


def idle_priority() -> bool:
    """Put every thread of this process (and so every thread it starts later) in Linux's
    SCHED_IDLE class: it then runs only on CPU time nothing else wants and never preempts
    the control loop's nodes when a message wakes it. False where the OS has no such class."""
    policy = getattr(os, "SCHED_IDLE", None)
    if policy is None or not os.path.isdir("/proc/self/task"):
        return False
    for tid in _threads():
        with contextlib.suppress(OSError):  # a thread that has just ended
            os.sched_setscheduler(tid, policy, os.sched_param(0))
    return True


def private_getter() -> Callable[[str, Any], Any]:
    import rospy

    def get(name: str, default: Any) -> Any:
        return rospy.get_param("~" + name, default)

    return get


def latest_time(stamp: Any = None, max_lead_s: float = 0.1) -> Any:
    """This node's ROS time, or ``stamp`` (a rospy Time) where that is later by at most
    ``max_lead_s``. Under sim time /clock comes on its own connection, so its thread may run
    after that of a message the simulator sent after the clock: a message stamped a step
    ahead of this node's clock shows the clock lags, and its stamp is the current time. A
    stamp further ahead is a sender's clock skew (a robot driver's) and is ignored."""
    import rospy

    now = rospy.get_rostime()
    if stamp is None or not stamp > now:
        return now
    return stamp if (stamp - now).to_sec() <= max_lead_s else now


def step_dt(previous: Any, now: Any, rate_hz: float) -> float:
    """Seconds between two event-driven steps (rospy Times), 1/rate_hz for the first one,
    kept within 0.2x..5x of it so a stall or a burst cannot kick the PIDs."""
    nominal = 1.0 / rate_hz
    dt = nominal if previous is None else (now - previous).to_sec()
    return float(min(max(dt, 0.2 * nominal), 5.0 * nominal))


def every(rate_hz: float, step: Callable[[], None], wall: bool = False) -> None:
    """Call ``step`` at ``rate_hz`` until shutdown: in ROS time (sim time under
    /use_sim_time; a jump back of the clock, a restarted simulator, is not an error), or with
    ``wall`` in wall-clock time. A watchdog wants ``wall``: it only compares ROS-time stamps,
    and under sim time rospy.Rate wakes its thread at every /clock tick, which takes the GIL
    from the thread running the control loop's step (measured: about 5 % of a campaign's
    real-time factor)."""
    import time

    import rospy

    if wall:
        period = 1.0 / rate_hz
        while not rospy.is_shutdown():
            step()
            time.sleep(period)
        return
    rate = rospy.Rate(rate_hz)
    while not rospy.is_shutdown():
        step()
        with contextlib.suppress(rospy.ROSTimeMovedBackwardsException):
            rate.sleep()
