"""``solo-report``: metrics, plots, an HTML page and a video of one recorded run.

    solo-report BAG [--out DIR] [--scenario FILE] [--no-video] [--video-fps 30]
                    [--video-seconds S] [--compare OTHER_BAG] [--json]

(also ``python -m solo_sim_bridge.report``). Reads the MCAP written by ``solo-launch`` and writes
into DIR (default ``reports/<bag name>``): ``metrics.json``, the PNG plots, ``report.html``,
``video.mp4`` and ``frame.png``. ``--json`` prints the metrics as the last stdout line.
``--compare OTHER_BAG`` adds ``transition_comparison``: each gait change beside the same change in
another run of the scenario, both measured over one window (:func:`transition_comparison`).

This module holds the bag reader and the metrics, all pure numpy on arrays so they can be tested
on synthetic data; plots, HTML and video live in :mod:`solo_sim_bridge.report_plots`.

Frames: ground truth pose in world, its twist in base_link; velocities are compared in the
*heading frame* (world rotated by -yaw), the frame ``cmd_vel`` is given in.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import MCAP0_MAGIC  # the first bytes of every MCAP file

from solo_msgs_py.convert import (
    foot_contacts_from_msg,
    joint_state_from_msg,
    odometry_from_msg,
    stamp_ns_of,
)
from solo_msgs_py.definitions import full_definition
from solo_msgs_py.gait_plan import gait_plan_from_msg, stance_forces_from_msg
from solo_msgs_py.robot import JOINT_NAMES, LEGS, N_JOINTS, TORQUE_LIMIT_NM
from solo_msgs_py.topics import (
    CMD_VEL,
    FOOT_CONTACTS,
    GAIT_PLAN,
    GROUND_TRUTH,
    JOINT_STATES,
    STANCE_FORCES,
    STATE_ESTIMATE,
)
from solo_sim_bridge.bag import iter_raw_messages

NS_PER_S = 1_000_000_000  # ns per s
N_LEGS = len(LEGS)
METRICS_FILE = "metrics.json"
DEFAULT_OUT_ROOT = Path("reports")  # relative to the working directory; git-ignored
MIN_COMMAND_NORM = 1e-3  # m/s or rad/s: below this a relative error is undefined (reported null)
GAIT_SIGNATURE_TOLERANCE = 1e-6  # -, change of duty factor / phase offset that counts as a change
MPC_STATUS_NAMES = {0: "solved", 1: "fallback", 2: "stand"}  # codes of stance/forces mpc/status
SUMMARY_SUFFIXES = (".json", ".summary.json", "_summary.json")  # launcher summary next to a bag
PAIR_TOLERANCE_S = 0.1  # s, gait changes of two bags this close in sim time are the same change
SWITCH_TICKS = 1.5  # a change done within this many plan ticks is a switch, not a blend


# =========================================================================== configuration
@dataclass(frozen=True)
class ReportConfig:
    """Thresholds and windows of the metrics."""

    contact_threshold_n: float = 1.0  # N, a foot is in contact when its normal force exceeds this
    transient_s: float = 0.5  # s skipped after each command change before averaging
    fall_height_m: float = 0.1  # m, base height below which the robot has fallen
    fall_tilt_rad: float = 1.0  # rad, base tilt (angle of base z from world z) beyond a fall
    torque_limit_nm: float = TORQUE_LIMIT_NM  # Nm, motor saturation
    torque_limit_tolerance_nm: float = 1e-3  # Nm, |tau| >= limit - this counts as saturated
    transition_half_window_s: float = 0.5  # s, window +- around a gait change
    steady_window_s: float = 1.0  # s of steady walking before a change used as the reference
    angular_filter_s: float = 0.02  # s, moving-average width on angular velocity before d/dt
    gait_change_merge_s: float = 0.05  # s, plan changes closer than this form one event
    min_gait_window_s: float = 0.3  # s, shorter constant-parameter stretches are not reported

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{f.name} must be finite and >= 0, got {value}")
        for name in ("fall_tilt_rad", "torque_limit_nm", "steady_window_s", "angular_filter_s"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


# =========================================================================== the recording
@dataclass(frozen=True, eq=False)
class Recording:
    """The arrays of one run, each stream with its own time vector [s, sim time].

    - ``truth_*``: /sim/ground_truth: position (N, 3) m world, quaternion (N, 4) xyzw
      base->world, linear (N, 3) m/s and angular (N, 3) rad/s velocity in base_link;
    - ``joint_*``: /joint_states q (M, 12) rad, dq (M, 12) rad/s, applied tau (M, 12) Nm;
    - ``contact_*``: /sim/foot_contacts normal force (K, 4) N, leg order;
    - ``cmd_*``: /cmd_vel at its log time: (C, 3) vx, vy [m/s heading frame], wz [rad/s];
    - ``est_*``: /state_estimate position (E, 3) m odom, quaternion (E, 4) xyzw base->odom,
      linear/angular (E, 3) in base_link;
    - ``plan_*``: /gait/plan duty factor (P,), phase (P, 4), in_stance (P, 4) bool, swing
      progress (P, 4), swing-foot position reference (P, 4, 3) m odom;
    - ``mpc_*``: /stance/forces forces (F, 4, 3) N world, status (F,), solve time (F,) ms;
    - ``truth_receive_t``: when the recorder received each /sim/ground_truth message [s, wall
      clock], from the MCAP publish time (``solo-launch`` writes the receive time there; a bag
      copied without it has publish time = log time, see :func:`real_time_from_recording`).
    """

    truth_t: np.ndarray
    truth_position: np.ndarray
    truth_quaternion: np.ndarray
    truth_linear: np.ndarray
    truth_angular: np.ndarray
    joint_t: np.ndarray
    joint_q: np.ndarray
    joint_dq: np.ndarray
    joint_tau: np.ndarray
    contact_t: np.ndarray
    contact_force: np.ndarray
    cmd_t: np.ndarray
    cmd: np.ndarray
    est_t: np.ndarray
    est_position: np.ndarray
    est_quaternion: np.ndarray
    est_linear: np.ndarray
    est_angular: np.ndarray
    plan_t: np.ndarray
    plan_duty: np.ndarray
    plan_phase: np.ndarray
    plan_in_stance: np.ndarray
    plan_swing_progress: np.ndarray
    plan_foot_ref: np.ndarray
    mpc_t: np.ndarray
    mpc_forces: np.ndarray
    mpc_status: np.ndarray
    mpc_solve_ms: np.ndarray
    truth_receive_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    truncated: bool = False  # the file ended early (writer killed); read up to its last record

    @property
    def t_start(self) -> float:
        return float(self.truth_t[0])

    @property
    def t_end(self) -> float:
        return float(self.truth_t[-1])


ProgressCallback = Callable[[float], None]  # fraction done in [0, 1]


class _BagReader:
    """Iterates (topic, log time [ns], publish time [ns], decoded message) over ``topics`` of
    an MCAP file.

    Reads record by record (:func:`solo_sim_bridge.bag.iter_raw_messages`), so a file cut short
    by a killed recorder is read up to its last complete record (``truncated`` is then set).
    Messages are decoded with mcap_ros2's CDR decoder from the type's full definition.
    """

    def __init__(self, path: Path, topics: set[str]) -> None:
        self.path = path
        self.topics = topics
        self.truncated = False
        self.fraction = 0.0  # of the file read so far

    def __iter__(self) -> Iterator[tuple[str, int, int, Any]]:
        from mcap.exceptions import McapError
        from mcap.records import Schema
        from mcap_ros2.decoder import DecoderFactory

        factory = DecoderFactory()
        decoders: dict[str, Callable[[bytes], Any]] = {}
        size = max(self.path.stat().st_size, 1)
        with open(self.path, "rb") as f:
            try:
                for raw in iter_raw_messages(f):
                    if raw.topic not in self.topics:
                        continue
                    decoder = decoders.get(raw.type_name)
                    if decoder is None:
                        schema = Schema(
                            id=len(decoders) + 1,  # the factory caches by id
                            name=raw.type_name,
                            encoding="ros2msg",
                            data=full_definition(raw.type_name).encode(),
                        )
                        decoder = factory.decoder_for("cdr", schema)
                        if decoder is None:
                            raise ValueError(f"bag: no CDR decoder for {raw.type_name}")
                        decoders[raw.type_name] = decoder
                    self.fraction = f.tell() / size
                    yield raw.topic, raw.log_time_ns, raw.publish_time_ns, decoder(raw.data)
            except McapError:
                self.truncated = True


def read_recording(path: str | Path, progress: ProgressCallback | None = None) -> Recording:
    """Decode the topics the report needs from an MCAP bag (rosbag2 layout, CDR).

    Raises ValueError if the file is not an MCAP file or has no ``/sim/ground_truth``
    (nothing to report on).
    """
    path = Path(path)
    with open(path, "rb") as f:
        if f.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
            raise ValueError(f"bag: {path} is not an MCAP file (it does not start with the magic)")
    topics = {
        "/" + s.name
        for s in (
            GROUND_TRUTH,
            JOINT_STATES,
            FOOT_CONTACTS,
            CMD_VEL,
            STATE_ESTIMATE,
            GAIT_PLAN,
            STANCE_FORCES,
        )
    }
    cols: dict[str, list] = {}

    def add(key: str, value: object) -> None:
        cols.setdefault(key, []).append(value)

    reader = _BagReader(path, topics)
    for topic, log_time_ns, publish_time_ns, msg in reader:
        if topic == "/" + GROUND_TRUTH.name:
            odo = odometry_from_msg(msg)
            add("truth_t", odo.stamp_ns)
            add("truth_receive_t", publish_time_ns)
            add("truth_position", odo.position)
            add("truth_quaternion", odo.orientation_xyzw)
            add("truth_linear", odo.linear_velocity_body)
            add("truth_angular", odo.angular_velocity_body)
        elif topic == "/" + JOINT_STATES.name:
            js = joint_state_from_msg(msg)
            add("joint_t", js.stamp_ns)
            add("joint_q", js.position)
            add("joint_dq", js.velocity)
            add("joint_tau", js.effort)
        elif topic == "/" + FOOT_CONTACTS.name:
            stamp, forces = foot_contacts_from_msg(msg)
            add("contact_t", stamp)
            add("contact_force", forces)
        elif topic == "/" + CMD_VEL.name:
            # Twist has no stamp: its log time is the sim time at which it was published.
            add("cmd_t", log_time_ns)
            add("cmd", [msg.linear.x, msg.linear.y, msg.angular.z])
        elif topic == "/" + STATE_ESTIMATE.name:
            odo = odometry_from_msg(msg)
            add("est_t", odo.stamp_ns)
            add("est_position", odo.position)
            add("est_quaternion", odo.orientation_xyzw)
            add("est_linear", odo.linear_velocity_body)
            add("est_angular", odo.angular_velocity_body)
        elif topic == "/" + GAIT_PLAN.name:
            plan = gait_plan_from_msg(msg)
            add("plan_t", stamp_ns_of(msg.header.stamp))
            add("plan_duty", plan.duty_factor)
            add("plan_phase", plan.phase)
            add("plan_in_stance", plan.in_stance)
            add("plan_swing_progress", plan.swing_progress)
            add("plan_foot_ref", plan.foot_position_ref)
        elif topic == "/" + STANCE_FORCES.name:
            sf = stance_forces_from_msg(msg)
            add("mpc_t", sf.stamp_ns)
            add("mpc_forces", sf.forces)
            add("mpc_status", sf.status)
            add("mpc_solve_ms", sf.solve_time_ms)
        if progress is not None:
            progress(reader.fraction)
    if not cols.get("truth_t"):
        raise ValueError(f"bag: {path} has no /{GROUND_TRUTH.name} messages")
    if progress is not None:
        progress(1.0)

    shapes = {
        "truth_position": (3,),
        "truth_quaternion": (4,),
        "truth_linear": (3,),
        "truth_angular": (3,),
        "joint_q": (N_JOINTS,),
        "joint_dq": (N_JOINTS,),
        "joint_tau": (N_JOINTS,),
        "contact_force": (N_LEGS,),
        "cmd": (3,),
        "est_position": (3,),
        "est_quaternion": (4,),
        "est_linear": (3,),
        "est_angular": (3,),
        "plan_duty": (),
        "plan_phase": (N_LEGS,),
        "plan_in_stance": (N_LEGS,),
        "plan_swing_progress": (N_LEGS,),
        "plan_foot_ref": (N_LEGS, 3),
        "mpc_forces": (N_LEGS, 3),
        "mpc_status": (),
        "mpc_solve_ms": (),
    }
    arrays: dict[str, np.ndarray] = {}
    for f in fields(Recording):
        if f.name == "truncated":
            continue
        values = cols.get(f.name, [])
        if f.name.endswith("_t"):
            arrays[f.name] = np.asarray(values, dtype=np.int64).astype(float) / NS_PER_S
        else:
            dtype = bool if f.name == "plan_in_stance" else float
            arrays[f.name] = np.asarray(values, dtype=dtype).reshape(
                (len(values),) + shapes[f.name]
            )
    return Recording(**arrays, truncated=reader.truncated)


# =========================================================================== kinematics helpers
def _check_array(a: object, shape_tail: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ValueError(
            f"{name}: expected shape (N, {', '.join(map(str, shape_tail))}), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or inf")
    return arr


def _check_times(t: object, n: int, name: str) -> np.ndarray:
    arr = np.asarray(t, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or inf")
    if n > 1 and np.any(np.diff(arr) < 0.0):
        raise ValueError(f"{name}: times must be non-decreasing")
    return arr


def rotation_matrices(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations base->world of (N, 4) quaternions (x, y, z, w), normalised here."""
    q = _check_array(quaternion_xyzw, (4,), "quaternion_xyzw")
    norm = np.linalg.norm(q, axis=1)
    if np.any(norm < 1e-9):
        raise ValueError("quaternion_xyzw: zero quaternion")
    x, y, z, w = (q / norm[:, None]).T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def heading_frame_velocity(
    quaternion_xyzw: np.ndarray, linear_body: np.ndarray, angular_body: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Base velocity in the heading frame and the world yaw rate.

    ``quaternion_xyzw`` (N, 4) base->world; ``linear_body``/``angular_body`` (N, 3) m/s, rad/s in
    base_link. Returns ((N, 3) m/s, the world velocity rotated by -yaw; (N,) rad/s, world z of
    the angular velocity).
    """
    rot = rotation_matrices(quaternion_xyzw)
    v_body = _check_array(linear_body, (3,), "linear_body")
    w_body = _check_array(angular_body, (3,), "angular_body")
    if not len(v_body) == len(w_body) == len(rot):
        raise ValueError("linear_body/angular_body: lengths differ from quaternion_xyzw")
    v_world = np.einsum("nij,nj->ni", rot, v_body)
    yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    v_heading = np.stack(
        [
            c * v_world[:, 0] + s * v_world[:, 1],
            -s * v_world[:, 0] + c * v_world[:, 1],
            v_world[:, 2],
        ],
        axis=1,
    )
    yaw_rate = np.einsum("nij,nj->ni", rot, w_body)[:, 2]
    return v_heading, yaw_rate


def tilt_angles(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """(N,) rad, angle between the base z axis and the world z axis."""
    rot = rotation_matrices(quaternion_xyzw)
    return np.arccos(np.clip(rot[:, 2, 2], -1.0, 1.0))


# =========================================================================== metrics
@dataclass(frozen=True)
class FallResult:
    """``fell``; ``fall_time_s`` the first sample past a limit [s] (None if no fall)."""

    fell: bool
    fall_time_s: float | None
    min_base_height_m: float
    max_tilt_rad: float


def detect_fall(
    t: np.ndarray,
    position: np.ndarray,
    quaternion_xyzw: np.ndarray,
    height_m: float,
    tilt_rad: float,
) -> FallResult:
    """Fall = base height (world z, m) < ``height_m`` or tilt > ``tilt_rad`` at any sample."""
    pos = _check_array(position, (3,), "position")
    times = _check_times(t, len(pos), "t")
    if len(pos) == 0:
        raise ValueError("position: empty")
    tilt = tilt_angles(quaternion_xyzw)
    down = (pos[:, 2] < height_m) | (tilt > tilt_rad)
    first = int(np.argmax(down)) if np.any(down) else None
    return FallResult(
        fell=first is not None,
        fall_time_s=None if first is None else float(times[first]),
        min_base_height_m=float(np.min(pos[:, 2])),
        max_tilt_rad=float(np.max(tilt)),
    )


@dataclass(frozen=True)
class CommandWindow:
    """A constant ``cmd_vel`` from ``t_start`` to ``t_end`` [s]: (vx, vy [m/s], wz [rad/s])."""

    t_start: float
    t_end: float
    command: tuple[float, float, float]


def command_windows(cmd_t: np.ndarray, cmd: np.ndarray, t_end: float) -> list[CommandWindow]:
    """Windows of constant command from the ``cmd_vel`` change times up to ``t_end`` [s].

    ``cmd_t`` (C,) s; ``cmd`` (C, 3). Repeated identical commands do not start a new window;
    commands at or after ``t_end`` are ignored.
    """
    values = _check_array(cmd, (3,), "cmd")
    times = _check_times(cmd_t, len(values), "cmd_t")
    starts: list[tuple[float, tuple[float, float, float]]] = []
    for ti, ci in zip(times, values, strict=True):
        c = (float(ci[0]), float(ci[1]), float(ci[2]))
        if ti >= t_end:
            break
        if starts and starts[-1][1] == c:
            continue
        if starts and starts[-1][0] == ti:
            starts[-1] = (float(ti), c)  # two commands in one tick: the last one holds
            continue
        starts.append((float(ti), c))
    ends = [s[0] for s in starts[1:]] + [float(t_end)]
    return [CommandWindow(s[0], e, s[1]) for s, e in zip(starts, ends, strict=True)]


def _relative(error: float, reference: float) -> float | None:
    return None if abs(reference) < MIN_COMMAND_NORM else error / abs(reference)


def velocity_tracking(
    windows: Sequence[CommandWindow],
    t: np.ndarray,
    v_heading: np.ndarray,
    yaw_rate: np.ndarray,
    transient_s: float,
) -> list[dict[str, Any]]:
    """Per command window, mean achieved velocity after the first ``transient_s`` seconds.

    ``t`` (N,) s; ``v_heading`` (N, 2 or 3) m/s heading frame; ``yaw_rate`` (N,) rad/s.
    Each row: window bounds, commanded and achieved vx, vy, wz, absolute errors, the relative
    planar-velocity error |v - v_cmd| / |v_cmd| and relative yaw-rate error (None when the
    command is ~0), and the number of samples averaged (0: window shorter than the transient).
    """
    v = np.asarray(v_heading, dtype=float)
    if v.ndim != 2 or v.shape[1] < 2:
        raise ValueError(f"v_heading: expected shape (N, 2+), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("v_heading: contains NaN or inf")
    times = _check_times(t, len(v), "t")
    wz = np.asarray(yaw_rate, dtype=float)
    if wz.shape != (len(v),) or not np.all(np.isfinite(wz)):
        raise ValueError(f"yaw_rate: expected a finite ({len(v)},) array")
    rows = []
    for w in windows:
        mask = (times >= w.t_start + transient_s) & (times < w.t_end)
        n = int(np.count_nonzero(mask))
        cvx, cvy, cwz = w.command
        row: dict[str, Any] = {
            "t_start": w.t_start,
            "t_end": w.t_end,
            "cmd_vx": cvx,
            "cmd_vy": cvy,
            "cmd_wz": cwz,
            "samples": n,
        }
        if n == 0:
            row.update(
                vx=None,
                vy=None,
                wz=None,
                vx_error=None,
                vy_error=None,
                wz_error=None,
                linear_relative_error=None,
                yaw_rate_relative_error=None,
            )
        else:
            vx, vy, wr = (
                float(np.mean(v[mask, 0])),
                float(np.mean(v[mask, 1])),
                float(np.mean(wz[mask])),
            )
            planar_error = math.hypot(vx - cvx, vy - cvy)
            row.update(
                vx=vx,
                vy=vy,
                wz=wr,
                vx_error=vx - cvx,
                vy_error=vy - cvy,
                wz_error=wr - cwz,
                linear_relative_error=_relative(planar_error, math.hypot(cvx, cvy)),
                yaw_rate_relative_error=_relative(abs(wr - cwz), cwz),
            )
        rows.append(row)
    return rows


def contact_flags(forces: np.ndarray, threshold_n: float) -> np.ndarray:
    """(K, 4) bool: normal force (K, 4) N above ``threshold_n``."""
    return _check_array(forces, (N_LEGS,), "forces") > threshold_n


def duty_factor_from_contacts(
    t: np.ndarray, in_contact: np.ndarray, t_start: float, t_end: float
) -> np.ndarray | None:
    """(4,) fraction of [t_start, t_end) each foot is in contact (time-weighted samples).

    ``t`` (K,) s, ``in_contact`` (K, 4) bool. Each sample holds until the next one (the last
    one for the median sample interval). None if no sample falls in the window.
    """
    flags = np.asarray(in_contact, dtype=bool)
    if flags.ndim != 2 or flags.shape[1] != N_LEGS:
        raise ValueError(f"in_contact: expected shape (K, 4), got {flags.shape}")
    times = _check_times(t, len(flags), "t")
    if not t_end > t_start:
        raise ValueError(f"t_end must be > t_start, got [{t_start}, {t_end}]")
    if len(times) < 2:
        return None
    dt = np.diff(times, append=times[-1] + float(np.median(np.diff(times))))
    mask = (times >= t_start) & (times < t_end)
    if not np.any(mask):
        return None
    weights = dt[mask]
    return (flags[mask] * weights[:, None]).sum(axis=0) / weights.sum()


@dataclass(frozen=True)
class GaitEvent:
    """The plan's gait parameters change over [t_start, t_end] [s] (a blend can take ticks)."""

    t_start: float
    t_end: float
    duty_before: float
    duty_after: float
    offsets_before: tuple[float, ...]  # (3,) -, phase of FR, HL, HR minus FL, in [0, 1)
    offsets_after: tuple[float, ...]


@dataclass(frozen=True)
class GaitWindow:
    """The plan's duty factor and phase offsets are constant over [t_start, t_end] [s]."""

    t_start: float
    t_end: float
    duty_factor: float
    offsets: tuple[float, ...]


def _phase_offsets(phase: np.ndarray) -> np.ndarray:
    """(P, 3) phase of FR, HL, HR relative to FL, wrapped to [0, 1) (rounded against 1-eps)."""
    off = np.mod(phase[:, 1:] - phase[:, :1], 1.0)
    return np.where(off > 1.0 - GAIT_SIGNATURE_TOLERANCE, 0.0, off)


def gait_segments(
    t: np.ndarray, duty: np.ndarray, phase: np.ndarray, merge_s: float, min_window_s: float
) -> tuple[list[GaitEvent], list[GaitWindow]]:
    """Split the plan into constant-parameter windows and the change events between them.

    ``t`` (P,) s; ``duty`` (P,) -; ``phase`` (P, 4) in [0, 1). A change of the duty factor or of
    a leg's phase offset (the gait pattern) marks a changing tick; changing ticks closer than
    ``merge_s`` form one event. Windows shorter than ``min_window_s`` are dropped; an event is
    kept only between two kept windows (the start-up tick is no transition).
    """
    d = np.asarray(duty, dtype=float)
    ph = _check_array(phase, (N_LEGS,), "phase")
    times = _check_times(t, len(ph), "t")
    if d.shape != (len(ph),) or not np.all(np.isfinite(d)):
        raise ValueError(f"duty: expected a finite ({len(ph)},) array")
    if len(times) == 0:
        return [], []
    offsets = _phase_offsets(ph)
    d_off = np.abs(np.diff(offsets, axis=0))
    d_off = np.minimum(d_off, 1.0 - d_off)  # circular difference
    changing = np.flatnonzero(
        (np.abs(np.diff(d)) > GAIT_SIGNATURE_TOLERANCE)
        | np.any(d_off > GAIT_SIGNATURE_TOLERANCE, axis=1)
    )  # index i: tick i -> i + 1 changes
    groups: list[list[int]] = []
    for i in changing:
        if groups and times[i] - times[groups[-1][-1] + 1] <= merge_s:
            groups[-1].append(int(i))
        else:
            groups.append([int(i)])
    # Constant stretches: [start index, end index] inclusive.
    bounds = [0] + [x for g in groups for x in (g[0], g[-1] + 1)] + [len(times) - 1]
    stretches = list(zip(bounds[0::2], bounds[1::2], strict=True))

    windows: list[GaitWindow | None] = []
    for a, b in stretches:
        if times[b] - times[a] < min_window_s:
            windows.append(None)
        else:
            windows.append(
                GaitWindow(
                    float(times[a]),
                    float(times[b]),
                    float(d[a]),
                    tuple(float(x) for x in offsets[a]),
                )
            )
    events = []
    for k, g in enumerate(groups):
        before, after = windows[k], windows[k + 1]
        if before is None or after is None:
            continue
        events.append(
            GaitEvent(
                t_start=float(times[g[0]]),
                t_end=float(times[g[-1] + 1]),
                duty_before=before.duty_factor,
                duty_after=after.duty_factor,
                offsets_before=before.offsets,
                offsets_after=after.offsets,
            )
        )
    return events, [w for w in windows if w is not None]


def moving_average(x: np.ndarray, width: int) -> np.ndarray:
    """(N, ...) centred moving average over ``width`` samples (edges use the samples there)."""
    arr = np.asarray(x, dtype=float)
    if width <= 1 or len(arr) == 0:
        return arr.copy()
    kernel = np.ones(width)
    flat = arr.reshape(len(arr), -1)
    out = np.empty_like(flat)
    counts = np.convolve(np.ones(len(arr)), kernel, mode="same")
    for j in range(flat.shape[1]):
        out[:, j] = np.convolve(flat[:, j], kernel, mode="same") / counts
    return out.reshape(arr.shape)


def angular_acceleration(
    t: np.ndarray, angular_velocity: np.ndarray, filter_s: float
) -> np.ndarray:
    """(N, 3) rad/s², d/dt of (N, 3) angular velocity [rad/s] after a ``filter_s`` moving mean."""
    w = _check_array(angular_velocity, (3,), "angular_velocity")
    times = _check_times(t, len(w), "t")
    if len(times) < 3:
        return np.zeros_like(w)
    dt = float(np.median(np.diff(times)))
    width = max(1, int(round(filter_s / dt))) if dt > 0 else 1
    return np.gradient(moving_average(w, width), times, axis=0)


def torque_jumps(tau: np.ndarray) -> np.ndarray:
    """(M - 1,) Nm, per tick the largest |tau[k+1] - tau[k]| over the joints of (M, 12) tau."""
    tau = _check_array(tau, (N_JOINTS,), "tau")
    if len(tau) < 2:
        return np.zeros(0)
    return np.max(np.abs(np.diff(tau, axis=0)), axis=1)


def _peak(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> float | None:
    mask = (t >= t0) & (t <= t1)
    return float(np.max(x[mask])) if np.any(mask) else None


def transition_metrics(
    events: Sequence[GaitEvent],
    truth_t: np.ndarray,
    angular_acceleration_norm: np.ndarray,
    tau_t: np.ndarray,
    tau_jump: np.ndarray,
    half_window_s: float,
    steady_window_s: float,
    earliest_steady_s: float = -math.inf,
) -> list[dict[str, Any]]:
    """Peaks of |base angular acceleration| [rad/s²] and per-tick torque jump [Nm] around each
    gait change ([t_start - h, t_end + h]) and in the steady window before it
    ([t_start - h - steady, t_start - h], not before the previous event's end + h).

    ``truth_t`` (N,) s with ``angular_acceleration_norm`` (N,); ``tau_t`` (M,) s with
    ``tau_jump`` (M - 1,) (jump k is assigned to time ``tau_t[k + 1]``).
    """
    jt = np.asarray(tau_t, dtype=float)[1:]
    if len(jt) != len(tau_jump):
        raise ValueError("tau_jump: must have one value less than tau_t")
    rows = []
    floor = earliest_steady_s
    for e in events:
        s1 = e.t_start - half_window_s
        s0 = max(s1 - steady_window_s, floor)
        a0, a1 = e.t_start - half_window_s, e.t_end + half_window_s
        steady_ok = s1 - s0 > 0.5 * steady_window_s
        row: dict[str, Any] = {
            "t_start": e.t_start,
            "t_end": e.t_end,
            "duty_before": e.duty_before,
            "duty_after": e.duty_after,
            "offsets_before": list(e.offsets_before),
            "offsets_after": list(e.offsets_after),
            "window": [a0, a1],
            "peak_angular_acceleration": _peak(truth_t, angular_acceleration_norm, a0, a1),
            "peak_torque_jump_nm": _peak(jt, tau_jump, a0, a1),
            "steady_window": [s0, s1] if steady_ok else None,
            "steady_peak_angular_acceleration": (
                _peak(truth_t, angular_acceleration_norm, s0, s1) if steady_ok else None
            ),
            "steady_peak_torque_jump_nm": _peak(jt, tau_jump, s0, s1) if steady_ok else None,
        }
        for key in ("angular_acceleration", "torque_jump_nm"):
            peak, ref = row[f"peak_{key}"], row[f"steady_peak_{key}"]
            row[f"ratio_{key.removesuffix('_nm')}"] = (
                peak / ref if peak is not None and ref is not None and ref > 0 else None
            )
        rows.append(row)
        floor = e.t_end + half_window_s
    return rows


def _rms(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> float | None:
    mask = (t >= t0) & (t <= t1)
    return float(np.sqrt(np.mean(np.square(x[mask])))) if np.any(mask) else None


@dataclass(frozen=True)
class TransitionSignals:
    """One recording's signals the transition figures are taken from.

    ``truth_t`` (N,) s with ``angular_acceleration`` (N,) rad/s², the norm of the base's;
    ``tau_t`` (M,) s with ``tau_jump`` (M - 1,) Nm (jump k at ``tau_t[k + 1]``); ``tick_s`` the
    plan's median interval (NaN with fewer than two plans).
    """

    truth_t: np.ndarray
    angular_acceleration: np.ndarray
    tau_t: np.ndarray
    tau_jump: np.ndarray
    tick_s: float


def transition_signals(rec: Recording, config: ReportConfig) -> TransitionSignals:
    """The :class:`TransitionSignals` of ``rec``."""
    alpha = np.linalg.norm(
        angular_acceleration(rec.truth_t, rec.truth_angular, config.angular_filter_s), axis=1
    )
    jumps = torque_jumps(rec.joint_tau) if len(rec.joint_t) else np.zeros(0)
    tick = float(np.median(np.diff(rec.plan_t))) if len(rec.plan_t) > 1 else math.nan
    return TransitionSignals(rec.truth_t, alpha, rec.joint_t, jumps, tick)


def gait_events(rec: Recording, config: ReportConfig) -> tuple[list[GaitEvent], list[GaitWindow]]:
    """The gait changes and the constant-gait windows of ``rec``'s plan (:func:`gait_segments`)."""
    if not len(rec.plan_t):
        return [], []
    return gait_segments(
        rec.plan_t,
        rec.plan_duty,
        rec.plan_phase,
        config.gait_change_merge_s,
        config.min_gait_window_s,
    )


def _transition_side(event: GaitEvent, signals: TransitionSignals, t0: float, t1: float) -> dict:
    duration = event.t_end - event.t_start
    kind = None
    if math.isfinite(signals.tick_s):
        kind = "switch" if duration <= SWITCH_TICKS * signals.tick_s else "blend"
    jump_t = np.asarray(signals.tau_t, dtype=float)[1:]
    return {
        "t_start": event.t_start,
        "t_end": event.t_end,
        "duration_s": duration,
        "kind": kind,
        "duty_before": event.duty_before,
        "duty_after": event.duty_after,
        "peak_angular_acceleration": _peak(signals.truth_t, signals.angular_acceleration, t0, t1),
        "rms_angular_acceleration": _rms(signals.truth_t, signals.angular_acceleration, t0, t1),
        "peak_torque_jump_nm": _peak(jump_t, signals.tau_jump, t0, t1),
    }


def transition_comparison(
    events: Sequence[GaitEvent],
    signals: TransitionSignals,
    other_events: Sequence[GaitEvent],
    other_signals: TransitionSignals,
    half_window_s: float,
    pair_tolerance_s: float = PAIR_TOLERANCE_S,
) -> dict[str, Any]:
    """Each gait change of one run beside the same change in another run of the same scenario
    (say ``transition: continuous`` against ``discrete``), both measured over ONE window.

    :func:`transition_metrics` takes each run's peaks over its own change ± ``half_window_s``,
    so a blend of 0.4 s is searched over a window 0.4 s longer than a switch, and a peak is the
    likelier the longer the window. Here a change is paired with the other run's change that
    starts within ``pair_tolerance_s`` of it (the nearest one, each used once) and both runs'
    figures come from ``[earlier start - h, later end + h]``: peak and RMS of the base angular
    acceleration [rad/s²] and peak per-tick torque jump [Nm]. ``kind`` says whether a change
    was a ``switch`` (done within ``SWITCH_TICKS`` plan ticks) or a ``blend``.

    Returns ``{"rows": [{"window", "this", "other"}, ...], "unpaired_this": n, "unpaired_other":
    m}``, rows in the order of ``events``.
    """
    rows = []
    used: set[int] = set()
    unpaired = 0
    for event in events:
        candidates = [
            (abs(o.t_start - event.t_start), j)
            for j, o in enumerate(other_events)
            if j not in used and abs(o.t_start - event.t_start) <= pair_tolerance_s
        ]
        if not candidates:
            unpaired += 1
            continue
        _, j = min(candidates)
        used.add(j)
        other = other_events[j]
        t0 = min(event.t_start, other.t_start) - half_window_s
        t1 = max(event.t_end, other.t_end) + half_window_s
        rows.append(
            {
                "window": [t0, t1],
                "this": _transition_side(event, signals, t0, t1),
                "other": _transition_side(other, other_signals, t0, t1),
            }
        )
    return {
        "rows": rows,
        "unpaired_this": unpaired,
        "unpaired_other": len(other_events) - len(used),
    }


def compare_recordings(rec: Recording, other: Recording, config: ReportConfig) -> dict[str, Any]:
    """:func:`transition_comparison` of two recordings of one scenario, ``rec`` as "this"."""
    return transition_comparison(
        gait_events(rec, config)[0],
        transition_signals(rec, config),
        gait_events(other, config)[0],
        transition_signals(other, config),
        config.transition_half_window_s,
    )


def torque_statistics(tau: np.ndarray, limit_nm: float, tolerance_nm: float) -> dict[str, Any]:
    """Per joint max |tau| [Nm] and fraction of samples at the limit; (M, 12) tau in Nm."""
    tau = _check_array(tau, (N_JOINTS,), "tau")
    if len(tau) == 0:
        return {"samples": 0}
    at_limit = np.abs(tau) >= limit_nm - tolerance_nm
    return {
        "samples": len(tau),
        "limit_nm": limit_nm,
        "max_abs_nm": dict(zip(JOINT_NAMES, np.max(np.abs(tau), axis=0).tolist(), strict=True)),
        "fraction_at_limit": dict(zip(JOINT_NAMES, at_limit.mean(axis=0).tolist(), strict=True)),
        "fraction_ticks_any_at_limit": float(np.mean(np.any(at_limit, axis=1))),
        "rms_nm": float(np.sqrt(np.mean(tau**2))),
    }


def force_statistics(rec: Recording, threshold_n: float) -> dict[str, Any]:
    """MPC ground reaction forces (world, N) and measured normal forces (N) per foot."""
    out: dict[str, Any] = {}
    if len(rec.mpc_t):
        f = rec.mpc_forces
        fz = f[:, :, 2]
        loaded = fz > threshold_n
        ratio = np.where(loaded, np.hypot(f[:, :, 0], f[:, :, 1]) / np.maximum(fz, 1e-9), 0.0)
        codes, counts = np.unique(rec.mpc_status.round().astype(int), return_counts=True)
        measured = rec.mpc_solve_ms[rec.mpc_solve_ms >= 0.0]
        out["mpc"] = {
            "max_fz_n": dict(zip(LEGS, fz.max(axis=0).tolist(), strict=True)),
            "mean_fz_in_stance_n": {
                leg: (float(fz[loaded[:, i], i].mean()) if loaded[:, i].any() else None)
                for i, leg in enumerate(LEGS)
            },
            "mean_total_fz_n": float(fz.sum(axis=1).mean()),
            "max_tangential_to_normal": float(ratio.max()),
            "status_fraction": {
                MPC_STATUS_NAMES.get(int(c), str(int(c))): float(n / len(rec.mpc_t))
                for c, n in zip(codes, counts, strict=True)
            },
            # Measured in realtime only by default (-1 in lockstep, see solo_mpc.node): None.
            "solve_time_ms_mean": float(measured.mean()) if measured.size else None,
            "solve_time_ms_max": float(measured.max()) if measured.size else None,
        }
    if len(rec.contact_t):
        fn = rec.contact_force
        touching = fn > threshold_n
        out["measured"] = {
            "max_normal_n": dict(zip(LEGS, fn.max(axis=0).tolist(), strict=True)),
            "mean_normal_in_contact_n": {
                leg: (float(fn[touching[:, i], i].mean()) if touching[:, i].any() else None)
                for i, leg in enumerate(LEGS)
            },
            "mean_total_normal_n": float(fn.sum(axis=1).mean()),
        }
    return out


def estimator_errors(rec: Recording) -> dict[str, Any] | None:
    """RMSE of /state_estimate against ground truth interpolated at the estimate stamps.

    Velocity: base_link linear velocity (3,) [m/s] (norm of the error vector); height: z [m]
    (odom and world share the start pose). None without estimates.
    """
    inside = (rec.est_t >= rec.t_start) & (rec.est_t <= rec.t_end)
    if not np.any(inside):
        return None
    te = rec.est_t[inside]

    def truth(a: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(te, rec.truth_t, a[:, j]) for j in range(a.shape[1])], 1)

    dv = rec.est_linear[inside] - truth(rec.truth_linear)
    dz = rec.est_position[inside, 2] - truth(rec.truth_position)[:, 2]
    return {
        "samples": int(len(te)),
        "velocity_rmse_mps": float(np.sqrt(np.mean(np.sum(dv**2, axis=1)))),
        "velocity_rmse_xyz_mps": np.sqrt(np.mean(dv**2, axis=0)).tolist(),
        "height_rmse_m": float(np.sqrt(np.mean(dz**2))),
        "height_bias_m": float(np.mean(dz)),
    }


def swing_tracking(
    rec: Recording, progress_window: tuple[float, float] = (0.1, 0.9)
) -> dict[str, Any] | None:
    """How closely the swing feet follow the gait plan's reference, in mid-swing.

    Each tick with a plan, joints and an estimate of the same stamp: a foot's position is the
    forward kinematics of the measured joints placed at the *estimated* base pose, the frame
    the plan and the controllers work in, and its error is the distance to the plan's
    reference of that tick. Ground truth would mix in the estimator's odometry drift, a few
    centimetres over a minute, which no swing controller can see or correct. Legs count while
    in swing with progress inside ``progress_window`` (lift-off and touchdown excluded).
    Distances in m; None when no tick qualifies.
    """
    from solo_swing.kinematics import all_foot_positions

    _, i_plan, i_joint = np.intersect1d(rec.plan_t, rec.joint_t, return_indices=True)
    _, i_common, i_est = np.intersect1d(rec.plan_t[i_plan], rec.est_t, return_indices=True)
    i_plan, i_joint = i_plan[i_common], i_joint[i_common]
    low, high = progress_window
    progress = rec.plan_swing_progress[i_plan]
    mask = ~rec.plan_in_stance[i_plan] & (progress > low) & (progress < high)
    ticks = np.flatnonzero(mask.any(axis=1))
    if not len(ticks):
        return None
    rotations = rotation_matrices(rec.est_quaternion[i_est[ticks]])
    errors = np.full((len(ticks), N_LEGS, 3), np.nan)
    for row, (k, rot) in enumerate(zip(ticks, rotations, strict=True)):
        feet = rec.est_position[i_est[k]] + all_foot_positions(rec.joint_q[i_joint[k]]) @ rot.T
        errors[row] = feet - rec.plan_foot_ref[i_plan[k]]
    counted = mask[ticks]
    distance = np.linalg.norm(errors[counted], axis=1)
    per_leg = {}
    for leg, name in enumerate(LEGS):
        leg_distance = np.linalg.norm(errors[counted[:, leg], leg], axis=1)
        per_leg[name] = float(np.sqrt(np.mean(leg_distance**2))) if len(leg_distance) else None
    return {
        "samples": int(len(distance)),
        "rms_m": float(np.sqrt(np.mean(distance**2))),
        "median_m": float(np.median(distance)),
        "p95_m": float(np.percentile(distance, 95)),
        "rms_xyz_m": np.sqrt(np.mean(errors[counted] ** 2, axis=0)).tolist(),
        "rms_per_leg_m": per_leg,
        "progress_window": [low, high],
    }


def duty_factor_table(
    rec: Recording, windows: Sequence[GaitWindow], threshold_n: float, skip_s: float
) -> list[dict[str, Any]]:
    """Per constant-gait window: planned beta, planned stance fraction and measured contact
    fraction per leg, after skipping ``skip_s`` at the window start (blend settling)."""
    rows = []
    flags = contact_flags(rec.contact_force, threshold_n) if len(rec.contact_t) else None
    for w in windows:
        t0 = min(w.t_start + skip_s, 0.5 * (w.t_start + w.t_end))
        row: dict[str, Any] = {
            "t_start": t0,
            "t_end": w.t_end,
            "planned_duty_factor": w.duty_factor,
            "phase_offsets": list(w.offsets),
            "planned_stance_fraction": None,
            "measured_duty_factor": None,
        }
        planned = duty_factor_from_contacts(rec.plan_t, rec.plan_in_stance, t0, w.t_end)
        if planned is not None:
            row["planned_stance_fraction"] = dict(zip(LEGS, planned.tolist(), strict=True))
        if flags is not None:
            measured = duty_factor_from_contacts(rec.contact_t, flags, t0, w.t_end)
            if measured is not None:
                row["measured_duty_factor"] = dict(zip(LEGS, measured.tolist(), strict=True))
                row["measured_mean"] = float(measured.mean())
                row["measured_minus_planned"] = float(measured.mean() - w.duty_factor)
        rows.append(row)
    return rows


def find_launcher_summary(bag: Path) -> dict[str, Any] | None:
    """The ``solo-launch --summary-json`` file next to ``bag`` (``<stem>.json`` and similar)."""
    for suffix in SUMMARY_SUFFIXES:
        candidate = bag.with_name(bag.stem + suffix)
        if candidate.is_file():
            try:
                data = json.loads(candidate.read_text())
            except (OSError, ValueError):
                continue
            if isinstance(data, dict):
                return data
    return None


def real_time_from_recording(rec: Recording) -> dict[str, Any] | None:
    """The run's real-time factor from the bag alone: sim time over wall time between the
    first and the last /sim/ground_truth message, the wall times being the recorder's receive
    times (MCAP publish time). ``None`` where the bag has no receive times: fewer than two
    samples, or publish time = log time (a bag copied or written without them), which would
    give exactly 1.0 whatever the run's pace.

    A launcher summary (``solo-launch --summary-json``) is preferred where there is one: the
    bridge times its own stepping, while this also counts how late the recorder received the
    first and the last message (a few ms).
    """
    receive, stamps = rec.truth_receive_t, rec.truth_t
    if receive.size < 2 or receive.size != stamps.size or np.array_equal(receive, stamps):
        return None
    wall = float(receive[-1] - receive[0])
    sim = float(stamps[-1] - stamps[0])
    if not (wall > 0.0 and sim > 0.0):
        return None
    return {
        "real_time_factor": round(sim / wall, 3),
        "wall_time_s": round(wall, 3),
        "sim_time_s": round(sim, 3),
        "mode": None,  # not in the bag
        "paced": None,
        "source": "recording",
    }


def compute_metrics(
    rec: Recording, config: ReportConfig, summary: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Every metric of the report as a JSON-ready dict (see the module docstring)."""
    fall = detect_fall(
        rec.truth_t,
        rec.truth_position,
        rec.truth_quaternion,
        config.fall_height_m,
        config.fall_tilt_rad,
    )
    v_heading, yaw_rate = heading_frame_velocity(
        rec.truth_quaternion, rec.truth_linear, rec.truth_angular
    )
    windows = command_windows(rec.cmd_t, rec.cmd, rec.t_end) if len(rec.cmd_t) else []
    events, gait_windows = gait_events(rec, config)
    signals = transition_signals(rec, config)
    alpha, jumps = signals.angular_acceleration, signals.tau_jump
    real_time = None
    if summary is not None:
        bridge = summary.get("bridge", {})
        if isinstance(bridge, dict) and "real_time_factor" in bridge:
            real_time = {
                "real_time_factor": bridge.get("real_time_factor"),
                "wall_time_s": bridge.get("wall_time_s"),
                "sim_time_s": bridge.get("sim_time_s"),
                "mode": bridge.get("mode"),
                "paced": bridge.get("paced"),  # realtime: after the warm-up (solo_sim_bridge.node)
                "source": "launcher summary",
            }
    if real_time is None:
        real_time = real_time_from_recording(rec)
    metrics: dict[str, Any] = {
        "sim_time_start_s": rec.t_start,
        "sim_time_end_s": rec.t_end,
        "duration_s": rec.t_end - rec.t_start,
        "bag_truncated": rec.truncated,
        "samples": {
            "ground_truth": len(rec.truth_t),
            "joint_states": len(rec.joint_t),
            "foot_contacts": len(rec.contact_t),
            "cmd_vel": len(rec.cmd_t),
            "state_estimate": len(rec.est_t),
            "gait_plan": len(rec.plan_t),
            "stance_forces": len(rec.mpc_t),
        },
        "fall": asdict(fall),
        "velocity_tracking": velocity_tracking(
            windows, rec.truth_t, v_heading, yaw_rate, config.transient_s
        ),
        "estimator": estimator_errors(rec),
        "swing_tracking": swing_tracking(rec) if len(rec.plan_t) else None,
        "torques": torque_statistics(
            rec.joint_tau, config.torque_limit_nm, config.torque_limit_tolerance_nm
        ),
        "forces": force_statistics(rec, config.contact_threshold_n),
        "duty_factor": duty_factor_table(
            rec, gait_windows, config.contact_threshold_n, config.transient_s
        ),
        "gait_transitions": transition_metrics(
            events,
            rec.truth_t,
            alpha,
            rec.joint_t,
            jumps,
            config.transition_half_window_s,
            config.steady_window_s,
            earliest_steady_s=rec.t_start + config.transient_s,
        ),
        "steady_overall": {
            "median_angular_acceleration": float(np.median(alpha)),
            "median_torque_jump_nm": float(np.median(jumps)) if len(jumps) else None,
        },
        "real_time": real_time,
        "config": asdict(config),
    }
    return metrics


def jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars/arrays converted, NaN/inf -> None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


# =========================================================================== CLI
def _positive_float(text: str) -> float:
    value = float(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="solo-report",
        description=(
            "Metrics (metrics.json), plots, report.html and an offscreen MuJoCo video of one "
            "solo-launch recording."
        ),
    )
    parser.add_argument("bag", type=Path, help="MCAP recording")
    parser.add_argument(
        "--out", type=Path, help="output folder (default: reports/<bag name> in the cwd)"
    )
    parser.add_argument("--scenario", type=Path, help="scenario YAML: marks pushes and changes")
    parser.add_argument("--no-video", action="store_true", help="skip the MP4 and frame.png")
    parser.add_argument("--video-fps", type=_positive_float, default=30.0, help="frames per s")
    parser.add_argument(
        "--video-seconds", type=_positive_float, help="render only the first S s of sim time"
    )
    parser.add_argument(
        "--compare",
        type=Path,
        metavar="OTHER_BAG",
        help=(
            "another recording of the same scenario (e.g. with the gait node's transition: "
            "discrete): its gait changes beside this bag's, each pair measured over one shared "
            "window"
        ),
    )
    parser.add_argument(
        "--json", action="store_true", help="print metrics.json as the last stdout line"
    )
    return parser


def _fmt(x: object, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def summary_lines(metrics: dict[str, Any]) -> list[str]:
    """A human-readable digest of the metrics for the terminal."""
    fall = metrics["fall"]
    lines = [
        (
            "bag truncated (writer killed?): read up to its last complete record; "
            if metrics.get("bag_truncated")
            else ""
        )
        + f"sim time {metrics['duration_s']:.3f} s; "
        + (f"FELL at t = {fall['fall_time_s']:.3f} s" if fall["fell"] else "no fall"),
        "velocity tracking (heading frame, after the transient):",
    ]
    for w in metrics["velocity_tracking"]:
        lines.append(
            f"  [{w['t_start']:6.2f}, {w['t_end']:6.2f}) s cmd ({w['cmd_vx']:+.2f}, "
            f"{w['cmd_vy']:+.2f}, {w['cmd_wz']:+.2f}) -> ({_fmt(w['vx'], '+.3f')}, "
            f"{_fmt(w['vy'], '+.3f')}, {_fmt(w['wz'], '+.3f')})  rel err "
            f"{_fmt(w['linear_relative_error'], '.2f')} / "
            f"{_fmt(w['yaw_rate_relative_error'], '.2f')}"
        )
    est = metrics["estimator"]
    if est:
        lines.append(
            f"estimator: velocity RMSE {est['velocity_rmse_mps']:.4f} m/s, "
            f"height RMSE {est['height_rmse_m']:.4f} m"
        )
    swing = metrics.get("swing_tracking")
    if swing:
        lines.append(
            f"swing feet vs the plan's reference (mid-swing, estimated frame): RMS "
            f"{1000 * swing['rms_m']:.1f} mm, p95 {1000 * swing['p95_m']:.1f} mm"
        )
    lines.append("duty factor (measured per leg FL FR HL HR vs planned beta):")
    for d in metrics["duty_factor"]:
        measured = d["measured_duty_factor"] or {}
        lines.append(
            f"  [{d['t_start']:6.2f}, {d['t_end']:6.2f}] s beta {d['planned_duty_factor']:.3f}: "
            + " ".join(_fmt(measured.get(leg)) for leg in LEGS)
        )
    for e in metrics["gait_transitions"]:
        lines.append(
            f"gait change at {e['t_start']:.3f} s (beta {e['duty_before']:.2f} -> "
            f"{e['duty_after']:.2f}): peak |alpha| {_fmt(e['peak_angular_acceleration'], '.1f')} "
            f"rad/s^2 (steady {_fmt(e['steady_peak_angular_acceleration'], '.1f')}), peak |dtau| "
            f"{_fmt(e['peak_torque_jump_nm'], '.3f')} Nm "
            f"(steady {_fmt(e['steady_peak_torque_jump_nm'], '.3f')})"
        )
    comparison = metrics.get("transition_comparison")
    if comparison:
        lines.append(f"gait changes against {comparison['other_bag']} (one window per pair):")
        for row in comparison["rows"]:
            this, other = row["this"], row["other"]
            lines.append(
                f"  {this['t_start']:.3f} s beta {this['duty_before']:.2f} -> "
                f"{this['duty_after']:.2f}, [{row['window'][0]:.2f}, {row['window'][1]:.2f}] s: "
                + "; ".join(
                    f"{name} {side['kind'] or '-'} {_fmt(side['duration_s'], '.3f')} s, peak "
                    f"|alpha| {_fmt(side['peak_angular_acceleration'], '.1f')} rms "
                    f"{_fmt(side['rms_angular_acceleration'], '.1f')} rad/s^2, peak |dtau| "
                    f"{_fmt(side['peak_torque_jump_nm'], '.3f')} Nm"
                    for name, side in (("this", this), ("other", other))
                )
            )
        unpaired = comparison["unpaired_this"] + comparison["unpaired_other"]
        if unpaired:
            lines.append(
                f"  unpaired gait changes: {comparison['unpaired_this']} here, "
                f"{comparison['unpaired_other']} in the other bag"
            )
    tq = metrics["torques"]
    if tq.get("samples"):
        lines.append(
            f"torques: max |tau| {max(tq['max_abs_nm'].values()):.3f} Nm, ticks with a joint at "
            f"the limit {100 * tq['fraction_ticks_any_at_limit']:.2f} %"
        )
    rt = metrics.get("real_time")
    if rt:
        paced = rt.get("paced")
        lines.append(
            f"real-time factor {rt['real_time_factor']} (from the {rt['source']})"
            + (f", paced part {paced['real_time_factor']}" if paced else "")
        )
    return lines


def _compare_with(rec: Recording, other_bag: Path, config: ReportConfig) -> dict[str, Any] | str:
    """``transition_comparison`` of ``rec`` against the recording ``other_bag``, or the reason
    it cannot be read."""
    from solo_sim_bridge import report_plots

    if not other_bag.is_file():
        return f"no such file: {other_bag}"
    bar = report_plots.ProgressBar("reading the other bag")
    try:
        other = read_recording(other_bag, progress=bar.update)
    except ValueError as exc:
        return str(exc)
    finally:
        bar.close()
    return {"other_bag": str(other_bag), **compare_recordings(rec, other, config)}


def run(args: argparse.Namespace) -> int:
    from solo_sim_bridge import report_plots

    bag: Path = args.bag
    if not bag.is_file():
        print(f"solo-report: no such file: {bag}", file=sys.stderr)
        return 2
    if args.compare is not None and not args.compare.is_file():
        print(f"solo-report: --compare: no such file: {args.compare}", file=sys.stderr)
        return 2
    out: Path = args.out if args.out is not None else DEFAULT_OUT_ROOT / bag.stem
    out.mkdir(parents=True, exist_ok=True)
    scenario = None
    if args.scenario is not None:
        from solo_sim_bridge.scenario import load_scenario

        scenario = load_scenario(args.scenario)

    bar = report_plots.ProgressBar("reading bag")
    try:
        rec = read_recording(bag, progress=bar.update)
    except ValueError as exc:
        bar.close()
        print(f"solo-report: {exc}", file=sys.stderr)
        return 2
    bar.close()
    config = ReportConfig()
    metrics = compute_metrics(rec, config, find_launcher_summary(bag))
    metrics["bag"] = str(bag)
    if args.compare is not None:
        comparison = _compare_with(rec, args.compare, config)
        if isinstance(comparison, str):
            print(f"solo-report: --compare: {comparison}", file=sys.stderr)
            return 2
        metrics["transition_comparison"] = comparison
    if scenario is not None:
        metrics["scenario"] = {
            "source": str(args.scenario),
            "gait": scenario.gait,
            "gait_changes": [{"t": g.t, **g.parameters} for g in scenario.gait_changes],
            "pushes": [
                {"t": p.t, "force": list(p.force), "duration": p.duration} for p in scenario.pushes
            ],
        }

    plots = report_plots.write_plots(rec, metrics, out, scenario)
    video: dict[str, Any] = {"status": "skipped", "message": "--no-video"}
    if not args.no_video:
        video = report_plots.render_video(rec, out, fps=args.video_fps, seconds=args.video_seconds)
    metrics["video"] = video
    metrics["plots"] = [p.name for p in plots]
    metrics = jsonable(metrics)
    (out / METRICS_FILE).write_text(json.dumps(metrics, indent=2))
    report_plots.write_html(metrics, plots, out)

    for line in summary_lines(metrics):
        print(line)
    if video["status"] == "ok":
        print(
            f"video: {video['path']} ({video['frames']} frames, rendered at "
            f"{video['render_fps']:.1f} fps)"
        )
    else:
        print(f"video: {video['status']}: {video['message']}")
    print(f"report: {out / 'report.html'}")
    if args.json:
        print(json.dumps(metrics, separators=(",", ":")))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``solo-report``."""
    return run(build_parser().parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
