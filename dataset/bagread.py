"""One trial bag -> one trials-table row and its steps, read with rosbags (ROS 1 typestore).

Only the profile's topics are deserialised. Every way a bag can be unusable (empty,
truncated, not a bag, required topics missing, no valid side readings) raises ``SkipSource``
with a one-line reason; nothing unusable becomes a row.
"""

from __future__ import annotations

import gc
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np

from dataset import features as ft
from dataset.errors import SkipSource
from dataset.profiles import TopicProfile
from dataset.records import TrialRow
from dataset.runconfig import legacy_config
from nodes.common import topics
from nodes.common.records import TrialResult
from nodes.control.docking import Phase

NS = 1e-9


@dataclass
class TrialData:
    """A trials-table row and the steps-table columns of one trial."""

    trial: TrialRow
    steps: Dict[str, np.ndarray]
    # the whole resolved config the trial ran with (config/agv.yaml layout); its hash is the
    # row's config_hash
    config: Dict[str, Any] = field(default_factory=dict)


Series = Dict[str, Tuple[List[int], List[Any]]]
Joints = Tuple[np.ndarray, np.ndarray, np.ndarray]  # stamps, wheel angles, wheel speeds
Truth = Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # stamps, x, y, yaw


def read_topics(path: Path, wanted: Tuple[str, ...], store: Any) -> Series:
    """{topic: (stamps_ns, messages)} for the wanted topics present in the bag."""
    from rosbags.rosbag1 import Reader

    if path.stat().st_size == 0:
        raise SkipSource("empty file")
    out: Series = {}
    collecting = gc.isenabled()
    gc.disable()  # thousands of live message objects would trigger many useless collections
    try:
        with Reader(path) as reader:
            conns = [c for c in reader.connections if c.topic in wanted]
            for topic in {c.topic for c in conns}:
                out[topic] = ([], [])
            if not conns:
                return out
            for conn, stamp, raw in reader.messages(connections=conns):
                stamps, msgs = out[conn.topic]
                stamps.append(stamp)
                msgs.append(store.deserialize_ros1(raw, conn.msgtype))
    except SkipSource:
        raise
    except Exception as err:  # rosbags raises several types for broken files
        text = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise SkipSource(f"not a readable ROS 1 bag ({text})") from err
    finally:
        if collecting:
            gc.enable()
    return out


def _json(series: Series, topic: str) -> Dict[str, Any]:
    _, msgs = series[topic]
    try:
        value = json.loads(msgs[-1].data)
    except (ValueError, AttributeError) as err:
        raise SkipSource(f"{topic}: not a JSON object ({err})") from err
    if not isinstance(value, dict):
        raise SkipSource(f"{topic}: not a JSON object")
    return value


def _values(
    series: Series, topic: str, field: str, scale: float = 1.0
) -> Tuple[np.ndarray, np.ndarray]:
    """Stamps and one numeric field (times ``scale``) of every message on ``topic``."""
    stamps, msgs = series.get(topic, ([], []))
    values = np.array([getattr(m, field) for m in msgs], dtype=float) * scale
    return np.asarray(stamps, dtype=np.int64), values


def initial_front(series: Series, profile: TopicProfile, start_ns: int) -> float:
    """The forward sensors' reading at the docking's start: per sensor its last message at
    or before ``start_ns`` (else its first), valid inside the message's own (min, max) range;
    the larger of the valid ones (a beam angled toward the side wall sees that wall, nearer
    than what lies ahead); NaN when neither is valid or the bag has no forward sensors."""
    found = []
    for topic in profile.forward:
        stamps, msgs = series.get(topic, ([], [])) if topic else ([], [])
        if not msgs:
            continue
        before = [k for k, stamp in enumerate(stamps) if stamp <= start_ns]
        msg = msgs[before[-1] if before else 0]
        value, low, high = float(msg.range), float(msg.min_range), float(msg.max_range)
        if np.isfinite(value) and low < value < high:
            found.append(value * profile.forward_scale_mm)
    return max(found) if found else float("nan")


def _joints(series: Series, profile: TopicProfile) -> Joints:
    """Stamps, wheel angles (n, 2) and wheel speeds (n, 2), left then right (by joint name)."""
    stamps, msgs = series.get(profile.joint_states, ([], []))
    pos, vel = np.full((len(msgs), 2), np.nan), np.full((len(msgs), 2), np.nan)
    if msgs:
        names = list(msgs[0].name)
        order = [names.index(j) if j in names else k for k, j in enumerate(profile.joint_names)]
        if all(len(m.position) > max(order) and list(m.name) == names for m in msgs):
            pos = np.array([m.position for m in msgs], dtype=float)[:, order]
        if all(len(m.velocity) > max(order) for m in msgs):
            vel = np.array([m.velocity for m in msgs], dtype=float)[:, order]
    return np.asarray(stamps, dtype=np.int64), pos, vel


def read_trial_bag(path: Path, profile: TopicProfile, store: Any) -> TrialData:
    series = read_topics(path, profile.wanted(), store)
    missing = [t for t in profile.required() if not series.get(t, ([], []))[0]]
    if missing:
        raise SkipSource("missing required topics: " + ", ".join(missing))
    if profile.metadata is None:
        return _legacy_trial(series, profile)
    return _agv_trial(series, profile)


def _telemetry(series: Series, profile: TopicProfile) -> Tuple[np.ndarray, Dict[str, np.ndarray]]:
    assert profile.telemetry is not None
    stamps, msgs = series[profile.telemetry]
    label = msgs[0].layout.dim[0].label if msgs[0].layout.dim else topics.telemetry_label()
    names = label.split(",")
    data = np.array([np.asarray(m.data, dtype=float) for m in msgs])
    if data.ndim != 2 or data.shape[1] != len(names):
        raise SkipSource(f"{profile.telemetry}: rows do not match its label {label!r}")
    return np.asarray(stamps, dtype=np.int64), {n: data[:, i] for i, n in enumerate(names)}


ACTIVE_CODES = [float(p) for p in Phase if p != Phase.IDLE and not p.final]


def trial_rows(tel: Dict[str, np.ndarray]) -> np.ndarray:
    """Telemetry rows of the docking itself: from the first step with an active phase.

    A ROS campaign's bag opens at the reset; until the docking node starts, its telemetry
    still shows the previous trial's filtered readings (phase idle or final). Nothing moves
    before the start. Telemetry without ``phase_code`` (older bags) is used whole.
    """
    code = tel.get("phase_code")
    if code is None:
        return np.arange(len(next(iter(tel.values()))))
    active = np.flatnonzero(np.isin(code, ACTIVE_CODES))
    if len(active) == 0:
        raise SkipSource("the docking never started (no active phase in the telemetry)")
    return np.arange(active[0], len(code))


def _agv_trial(series: Series, profile: TopicProfile) -> TrialData:
    meta = _json(series, str(profile.metadata))
    try:
        result = TrialResult.from_json(_json(series, str(profile.result)))
    except ValueError as err:
        raise SkipSource(f"{profile.result}: {err}") from err
    t, tel = _telemetry(series, profile)
    rows = trial_rows(tel)
    t, tel = t[rows], {k: v[rows] for k, v in tel.items()}
    for key in ("front_mm", "rear_mm"):
        if key not in tel:
            raise SkipSource(f"{profile.telemetry}: no {key} field")
    first = ft.first_valid(tel["front_mm"], tel["rear_mm"])
    if first is None:
        raise SkipSource(f"{profile.telemetry}: no valid side readings")
    distance, angle = ft.initial_pose(tel["front_mm"][first], tel["rear_mm"][first])
    joints = _joints(series, profile)
    truth = _ground_truth(series, profile)
    steps = _agv_steps(series, profile, t, tel, joints, truth)
    distance_mm, source = _docking_distance(profile, joints, truth)
    config = meta.get("config")
    if not isinstance(config, dict) or not isinstance(meta.get("config_hash"), str):
        raise SkipSource(
            f"{topics.METADATA}: no resolved config (recorded before configs travelled with "
            "the data); re-record the trial"
        )
    row = TrialRow(
        **_metadata_columns(meta),
        config_hash=meta["config_hash"],
        distance_from_wall=distance,
        rotation_angle=angle,
        outcome=result.outcome,
        docking_time=_number(result.docking_time_s),
        docking_distance=distance_mm,
        distance_source=source,
        distance_error_mm=_number(result.distance_error_mm),
        angle_error_rad=_number(result.angle_error_rad),
        front_error_mm=_number(result.front_error_mm),
        steps=len(t),
        initial_front_distance=initial_front(series, profile, int(t[0])),
        end_wall_ahead=_number(meta.get("end_wall_ahead_mm")) if meta["wall"] == "L" else np.nan,
    )
    return TrialData(row, steps, config)


def _number(value: Any) -> float:
    return float(value) if value is not None else float("nan")


def _metadata_columns(meta: Dict[str, Any]) -> Dict[str, Any]:
    try:
        wall = str(meta["wall"])
        return {
            "trial_id": int(meta["trial_id"]),
            "driver": str(meta.get("driver", "unknown")),
            "wall_type": wall,
            "sensor": str(meta.get("sensor", "pololu")),
            "controller": str(meta.get("controller", "unknown")),
            "noise_seed": str(meta.get("noise_seed", "")),
            "base_speed": float(meta["base_speed_rad_s"]),
            "distance_setpoint": float(meta["distance_setpoint_mm"]),
            "front_setpoint": _number(meta.get("front_setpoint_mm")) if wall == "L" else np.nan,
        }
    except (KeyError, TypeError, ValueError) as err:
        raise SkipSource(f"{topics.METADATA}: missing or bad field {err}") from err


def _agv_steps(
    series: Series,
    profile: TopicProfile,
    t: np.ndarray,
    tel: Dict[str, np.ndarray],
    joints: Joints,
    truth: Truth,
) -> Dict[str, np.ndarray]:
    steps = {"time_s": (t - t[0]) * NS}
    steps.update({name: tel.get(name, np.full(len(t), np.nan)) for name in topics.TELEMETRY_FIELDS})
    js, _, vel = joints
    for j, side in enumerate(("left", "right")):
        steps[f"{side}_speed_rad_s"] = ft.asof(js, vel[:, j], t)
        stamps, values = _values(series, profile.setpoints[j], "data")
        steps[f"{side}_setpoint_rad_s"] = ft.asof(stamps, values, t)
        stamps, values = _values(series, profile.pwm[j], "data")
        steps[f"{side}_pwm"] = ft.asof(stamps, values, t)
    steps["phase"] = _phases(series, profile, t)
    gt_t, x, y, yaw = truth
    for name, values in (("x_mm", x), ("y_mm", y), ("yaw_rad", yaw)):
        steps[name] = ft.asof(gt_t, values, t)
    return steps


def _phases(series: Series, profile: TopicProfile, t: np.ndarray) -> np.ndarray:
    stamps, msgs = series.get(str(profile.phase), ([], []))
    names = np.array([""] + [str(m.data) for m in msgs], dtype=object)
    idx = np.searchsorted(np.asarray(stamps, dtype=np.int64), t, side="right")
    return names[idx]


def _ground_truth(series: Series, profile: TopicProfile) -> Truth:
    stamps, msgs = series.get(str(profile.ground_truth), ([], []))
    poses = [m.pose.pose for m in msgs]
    xyzw = np.array(
        [(p.position.x, p.position.y, p.orientation.z, p.orientation.w) for p in poses],
        dtype=float,
    ).reshape(len(poses), 4)
    yaw = 2.0 * np.arctan2(xyzw[:, 2], xyzw[:, 3])
    return np.asarray(stamps, dtype=np.int64), xyzw[:, 0] * 1000.0, xyzw[:, 1] * 1000.0, yaw


def _docking_distance(profile: TopicProfile, joints: Joints, truth: Truth) -> Tuple[float, str]:
    """Path length from ground truth, else from the wheel angles (and which it was)."""
    if len(truth[0]):
        return ft.path_length_mm(truth[1], truth[2]), "ground_truth"
    _, pos, _ = joints
    if len(pos) < 2 or not np.isfinite(pos).all():
        raise SkipSource(f"no ground truth and no wheel angles on {profile.joint_states}")
    return ft.wheel_path_mm(pos[:, 0], pos[:, 1], profile.wheel_radius_mm), "wheel_odometry"


def _legacy_trial(series: Series, profile: TopicProfile) -> TrialData:
    """A bag with no trial topics: side ranges and joint states only (profile defaults)."""
    t, front = _values(series, profile.side_front, "range", profile.range_scale_mm)
    _, rear = _values(series, profile.side_rear, "range", profile.range_scale_mm)
    n = min(len(front), len(rear))
    front, rear, t = front[:n], rear[:n], t[:n]
    first = ft.first_valid(front, rear)
    if first is None:
        topics_ = f"{profile.side_front}, {profile.side_rear}"
        raise SkipSource(f"no valid side readings on {topics_} (all 0 or out of range)")
    js, pos, vel = _joints(series, profile)
    speeds = np.abs(np.nan_to_num(vel)).max(axis=1) if len(vel) else np.zeros(0)
    moving = np.flatnonzero(speeds > 0.1)
    if len(moving) == 0:
        raise SkipSource(f"the robot never moved ({profile.joint_states} speeds all 0)")
    distance, angle = ft.initial_pose(front[first], rear[first])
    start, end = js[moving[0]], js[moving[-1]]
    steps = {
        "time_s": (t - t[0]) * NS,
        "front_mm": front,
        "rear_mm": rear,
        "left_speed_rad_s": ft.asof(js, vel[:, 0], t),
        "right_speed_rad_s": ft.asof(js, vel[:, 1], t),
    }
    digest, config = legacy_config()
    row = TrialRow(
        trial_id=0,
        driver="legacy-robot",
        wall_type=profile.wall_type,
        sensor="legacy",
        controller="legacy",
        config_hash=digest,
        noise_seed="",
        base_speed=float(np.median(np.abs(vel[moving]).mean(axis=1))),
        distance_setpoint=profile.distance_setpoint_mm,
        front_setpoint=np.nan,
        distance_from_wall=distance,
        rotation_angle=angle,
        outcome="unknown",
        docking_time=(end - start) * NS,
        docking_distance=ft.wheel_path_mm(pos[:, 0], pos[:, 1], profile.wheel_radius_mm),
        distance_source="wheel_odometry",
        distance_error_mm=np.nan,
        angle_error_rad=np.nan,
        front_error_mm=np.nan,
        steps=n,
    )
    return TrialData(row, steps, config)
