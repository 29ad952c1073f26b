"""Offline replay of the state estimator on a recording, scored against the simulator's truth.

``python -m solo_estimator.replay BAG [--plot OUT.png] [--json] [--config-override k=v ...]``

The pure core (:class:`~solo_estimator.estimator.StateEstimator`) is re-run on the bag's
``/joint_states`` + ``/imu`` in stamp order, fed exactly as the live node feeds it (see
``solo_estimator.node``): tick t uses the sensors stamped t and the contact trust of the
``/gait/plan`` stamped t − control period; if that plan is missing, the latest earlier plan; full
trust before any plan. Its estimate, and the estimate the live node recorded on
``/state_estimate``, are compared with ``/sim/ground_truth``.

Conventions of the metrics (``TrackingMetrics``):

- velocity: the base linear velocity in ``base_link`` (the twist convention of
  ``nav_msgs/Odometry``, REP-105), each estimate in its own estimated base frame against the
  truth in the true base frame;
- height: the position's z (odom and world share the floor at z = 0);
- xy drift: odom starts where the estimator was reset, not at the world origin, so xy is scored
  as displacement: (estimate(end) − estimate(start)) − (truth(end) − truth(start)) over the
  scored interval;
- roll, pitch: ZYX Euler angles of each orientation, differences wrapped to (−π, π].

Samples are matched by their exact integer-nanosecond stamps. Nothing here imports rclpy: raw
CDR is decoded with ``mcap_ros2`` against the definitions of ``solo_msgs_py.definitions``.
"""

from __future__ import annotations

import argparse
import dataclasses
import enum
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from solo_estimator.estimator import (
    SensorRejected,
    StateEstimator,
    StateEstimatorConfig,
    contact_trust_from_schedule,
)
from solo_msgs_py import convert, topics
from solo_msgs_py.definitions import full_definition
from solo_msgs_py.gait_plan import gait_plan_from_msg
from solo_msgs_py.robot import N_JOINTS
from solo_sim_bridge.bag import absolute_topic, iter_raw_messages

DEFAULT_CONTROL_PERIOD_S = 0.002  # s, the estimator node's default ``control_period``
WALKING_COMMAND_THRESHOLD = 1e-6  # m/s and rad/s: a plan command above this means walking
N_FEET = 4
FULL_TRUST = np.ones(N_FEET)  # before the first gait plan every foot is trusted, as in the node
EXIT_INPUT_ERROR = 2  # process exit code for a missing/unusable bag or a bad option
SETTLING_TIME_S = 0.1  # s after the first tick: a filter started mid-run has caught up by then
PLOT_DPI = 110  # dots per inch of the --plot PNG
PLOT_SIZE_IN = (12.0, 11.0)  # inches, width x height of the --plot figure

_JOINT_STATES = absolute_topic(topics.JOINT_STATES.name)
_IMU = absolute_topic(topics.IMU.name)
_GAIT_PLAN = absolute_topic(topics.GAIT_PLAN.name)
_GROUND_TRUTH = absolute_topic(topics.GROUND_TRUTH.name)
_STATE_ESTIMATE = absolute_topic(topics.STATE_ESTIMATE.name)
REQUIRED_TOPICS = (_JOINT_STATES, _IMU, _GROUND_TRUTH)
OPTIONAL_TOPICS = (_GAIT_PLAN, _STATE_ESTIMATE)
_TOPIC_TYPES = {
    _JOINT_STATES: topics.JOINT_STATES.type_name,
    _IMU: topics.IMU.type_name,
    _GAIT_PLAN: topics.GAIT_PLAN.type_name,
    _GROUND_TRUTH: topics.GROUND_TRUTH.type_name,
    _STATE_ESTIMATE: topics.STATE_ESTIMATE.type_name,
}


class ReplayInputError(ValueError):
    """The bag cannot be replayed: missing, unreadable, or lacking a needed topic."""


# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class Trajectory:
    """N base states matched by stamp.

    - ``stamp_ns`` (N,) int64, sim time, ns, strictly increasing;
    - ``position`` (N, 3) m, base origin in the parent frame (world for the truth, odom for an
      estimate);
    - ``quaternion_xyzw`` (N, 4) unit, parent frame from base_link;
    - ``linear_velocity_body`` (N, 3) m/s, base velocity expressed in base_link.
    """

    stamp_ns: np.ndarray
    position: np.ndarray
    quaternion_xyzw: np.ndarray
    linear_velocity_body: np.ndarray

    def __post_init__(self) -> None:
        if np.ndim(self.stamp_ns) != 1:
            raise ValueError(f"stamp_ns must be 1-D, got shape {np.shape(self.stamp_ns)}")
        n = len(self)
        for name, width in (
            ("position", 3),
            ("quaternion_xyzw", 4),
            ("linear_velocity_body", 3),
        ):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n, width):
                raise ValueError(f"{name} must have shape ({n}, {width}), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ValueError(f"{name} contains NaN or inf")
        if n > 1 and np.any(np.diff(self.stamp_ns) <= 0):
            raise ValueError("stamp_ns must be strictly increasing")

    @property
    def t(self) -> np.ndarray:
        """(N,) sim time, s."""
        return np.asarray(self.stamp_ns, dtype=float) / convert.NS_PER_S

    def __len__(self) -> int:
        return int(np.shape(self.stamp_ns)[0])


@dataclass(frozen=True)
class SensorLog:
    """N sensor ticks (joint_states and imu sharing a stamp), in stamp order.

    ``stamp_ns`` (N,) int64 ns; ``q`` (N, 12) rad and ``dq`` (N, 12) rad/s in joint order;
    ``imu_quat_xyzw`` (N, 4) world from base_link; ``gyro_body`` (N, 3) rad/s and
    ``accel_body`` (N, 3) m/s² specific force, base_link.
    """

    stamp_ns: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    imu_quat_xyzw: np.ndarray
    gyro_body: np.ndarray
    accel_body: np.ndarray

    def __len__(self) -> int:
        return int(np.shape(self.stamp_ns)[0])


@dataclass(frozen=True)
class PlanLog:
    """M gait plans in stamp order: ``stamp_ns`` (M,) int64 ns; ``contact_trust`` (M, 4) in
    [0, 1], leg order, from ``contact_trust_from_schedule``; ``command`` (M, 3) vx, vy m/s,
    wz rad/s."""

    stamp_ns: np.ndarray
    contact_trust: np.ndarray
    command: np.ndarray

    def __len__(self) -> int:
        return int(np.shape(self.stamp_ns)[0])


@dataclass(frozen=True)
class Recording:
    """What a replay needs from one bag. ``recorded_estimate`` is None when the bag has no
    ``/state_estimate``; ``skipped_messages`` counts messages the converters rejected and
    sensor messages without a partner of the same stamp."""

    path: str
    sensors: SensorLog
    plans: PlanLog
    truth: Trajectory
    recorded_estimate: Trajectory | None
    skipped_messages: int


class ReplayStatus(str, enum.Enum):
    """``OK``: every sensor tick was fused; ``SAMPLES_REJECTED``: the estimator rejected some
    (skipped, as the node does)."""

    OK = "ok"
    SAMPLES_REJECTED = "samples_rejected"


@dataclass(frozen=True)
class ReplayResult:
    """The offline estimate (one sample per fused tick), the number of rejected ticks and of
    fused ticks with no trusted stance foot."""

    estimate: Trajectory
    status: ReplayStatus
    rejected_ticks: int
    no_contact_ticks: int


@dataclass(frozen=True)
class TrackingMetrics:
    """Error of an estimate against the truth over ``[t_start_s, t_end_s]`` (s), see the module
    docstring for the conventions.

    ``velocity_rmse_m_s``: RMS of |v_est − v_true| (3-D), base_link, m/s;
    ``velocity_rmse_axes_m_s``: per axis x, y, z, m/s; ``height_rmse_m``: m; ``xy_drift_end_m``:
    m; ``distance_travelled_m``: the truth's xy path length, m; ``roll_rmse_rad``,
    ``pitch_rmse_rad``: rad.
    """

    n_samples: int
    t_start_s: float
    t_end_s: float
    velocity_rmse_m_s: float
    velocity_rmse_axes_m_s: tuple[float, float, float]
    height_rmse_m: float
    xy_drift_end_m: float
    distance_travelled_m: float
    roll_rmse_rad: float
    pitch_rmse_rad: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class EstimateDifference:
    """Largest difference between two estimates over their common stamps: base position (xy
    relative to the first common sample, z absolute) m, body velocity m/s, orientation (angle
    of the relative rotation) rad."""

    n_samples: int
    max_position_m: float
    max_velocity_m_s: float
    max_orientation_rad: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


# --------------------------------------------------------------------------- loading
def _decoders(type_names: Sequence[str]) -> dict:
    factory = DecoderFactory()
    decoders = {}
    for schema_id, type_name in enumerate(sorted(set(type_names)), start=1):
        schema = Schema(
            id=schema_id,
            name=type_name,
            encoding="ros2msg",
            data=full_definition(type_name).encode(),
        )
        decoders[type_name] = factory.decoder_for("cdr", schema)
    return decoders


def _trajectory(samples: dict[int, convert.OdometryArrays]) -> Trajectory:
    stamps = sorted(samples)
    return Trajectory(
        stamp_ns=np.array(stamps, dtype=np.int64),
        position=np.array([samples[s].position for s in stamps]).reshape(-1, 3),
        quaternion_xyzw=np.array([samples[s].orientation_xyzw for s in stamps]).reshape(-1, 4),
        linear_velocity_body=np.array([samples[s].linear_velocity_body for s in stamps]).reshape(
            -1, 3
        ),
    )


def load_recording(path: str | Path) -> Recording:
    """Read the topics a replay needs from an MCAP bag (rosbag2 layout, CDR).

    Raises ``ReplayInputError`` if the file is missing or unreadable, or lacks one of
    ``REQUIRED_TOPICS`` (``/joint_states``, ``/imu``, ``/sim/ground_truth``) or its messages.
    Messages the converters reject are skipped and counted, as the live node skips them.
    """
    path = Path(path)
    if not path.is_file():
        raise ReplayInputError(f"no such bag file: {path}")
    decoders = _decoders(list(_TOPIC_TYPES.values()))
    joints: dict[int, convert.JointArrays] = {}
    imus: dict[int, convert.ImuArrays] = {}
    plans: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    odometry: dict[str, dict[int, convert.OdometryArrays]] = {
        _GROUND_TRUTH: {},
        _STATE_ESTIMATE: {},
    }
    skipped = 0
    try:
        with open(path, "rb") as stream:
            for raw in iter_raw_messages(stream):
                expected_type = _TOPIC_TYPES.get(raw.topic)
                if expected_type is None:
                    continue
                if raw.type_name != expected_type:
                    raise ReplayInputError(
                        f"{raw.topic} has type {raw.type_name!r}, expected {expected_type!r}"
                    )
                try:
                    msg = decoders[expected_type](raw.data)
                except Exception as exc:  # the CDR decoder raises many kinds on bad bytes
                    raise ReplayInputError(
                        f"{path}: undecodable {raw.topic} message: {exc!r}"
                    ) from exc
                try:
                    if raw.topic == _JOINT_STATES:
                        sample = convert.joint_state_from_msg(msg)
                        joints[sample.stamp_ns] = sample
                    elif raw.topic == _IMU:
                        sample = convert.imu_from_msg(msg)
                        imus[sample.stamp_ns] = sample
                    elif raw.topic == _GAIT_PLAN:
                        plan = gait_plan_from_msg(msg)
                        trust = contact_trust_from_schedule(
                            plan.in_stance, plan.stance_progress, plan.swing_progress
                        )
                        plans[plan.stamp_ns] = (trust, plan.command)
                    else:
                        sample = convert.odometry_from_msg(msg)
                        odometry[raw.topic][sample.stamp_ns] = sample
                except ValueError:
                    skipped += 1  # the node rejects such a message and carries on
    except (McapError, OSError) as exc:
        raise ReplayInputError(f"cannot read {path}: {exc}") from exc

    for topic, found in (
        (_JOINT_STATES, joints),
        (_IMU, imus),
        (_GROUND_TRUTH, odometry[_GROUND_TRUTH]),
    ):
        if not found:
            raise ReplayInputError(
                f"{path} has no usable {topic} messages (needs {', '.join(REQUIRED_TOPICS)})"
            )
    ticks = sorted(joints.keys() & imus.keys())
    if not ticks:
        raise ReplayInputError(f"{path}: no {_JOINT_STATES} and {_IMU} messages share a stamp")
    skipped += len(joints) + len(imus) - 2 * len(ticks)
    sensors = SensorLog(
        stamp_ns=np.array(ticks, dtype=np.int64),
        q=np.array([joints[s].position for s in ticks]).reshape(-1, N_JOINTS),
        dq=np.array([joints[s].velocity for s in ticks]).reshape(-1, N_JOINTS),
        imu_quat_xyzw=np.array([imus[s].orientation_xyzw for s in ticks]),
        gyro_body=np.array([imus[s].angular_velocity for s in ticks]),
        accel_body=np.array([imus[s].linear_acceleration for s in ticks]),
    )
    plan_stamps = sorted(plans)
    plan_log = PlanLog(
        stamp_ns=np.array(plan_stamps, dtype=np.int64),
        contact_trust=np.array([plans[s][0] for s in plan_stamps]).reshape(-1, N_FEET),
        command=np.array([plans[s][1] for s in plan_stamps]).reshape(-1, 3),
    )
    recorded = odometry[_STATE_ESTIMATE]
    return Recording(
        path=str(path),
        sensors=sensors,
        plans=plan_log,
        truth=_trajectory(odometry[_GROUND_TRUTH]),
        recorded_estimate=_trajectory(recorded) if recorded else None,
        skipped_messages=skipped,
    )


# --------------------------------------------------------------------------- replay
def contact_trust_for_tick(plans: PlanLog, stamp_ns: int, period_ns: int) -> np.ndarray:
    """The contact trust (4,) the node uses at tick ``stamp_ns`` (ns): the plan of the previous
    tick (``stamp_ns − period_ns``); if that one is missing, the latest plan stamped before the
    tick; before any plan, full trust."""
    if len(plans) == 0:
        return FULL_TRUST
    exact = int(np.searchsorted(plans.stamp_ns, stamp_ns - period_ns))
    if exact < len(plans) and plans.stamp_ns[exact] == stamp_ns - period_ns:
        return plans.contact_trust[exact]
    latest = int(np.searchsorted(plans.stamp_ns, stamp_ns)) - 1
    return plans.contact_trust[latest] if latest >= 0 else FULL_TRUST


def run_estimator(
    recording: Recording,
    config: StateEstimatorConfig | None = None,
    control_period_s: float = DEFAULT_CONTROL_PERIOD_S,
) -> ReplayResult:
    """Run a fresh ``StateEstimator`` over every sensor tick of ``recording``, in stamp order.

    ``control_period_s`` s: the node's control period, which picks the previous tick's plan.
    The first tick initialises the filter (``step`` resets it). A rejected tick
    (``SensorRejected`` or ``ValueError``) is skipped and counted, as the node does.
    """
    if not (math.isfinite(control_period_s) and control_period_s > 0.0):
        raise ValueError(f"control_period_s must be finite and > 0, got {control_period_s}")
    period_ns = convert.seconds_to_ns(control_period_s)
    estimator = StateEstimator(config)
    sensors = recording.sensors
    stamps: list[int] = []
    positions: list[np.ndarray] = []
    quaternions: list[np.ndarray] = []
    velocities: list[np.ndarray] = []
    rejected = 0
    no_contact = 0
    for i, stamp in enumerate(sensors.stamp_ns):
        trust = contact_trust_for_tick(recording.plans, int(stamp), period_ns)
        try:
            estimate = estimator.step(
                convert.seconds(int(stamp)),
                sensors.q[i],
                sensors.dq[i],
                sensors.imu_quat_xyzw[i],
                sensors.gyro_body[i],
                sensors.accel_body[i],
                trust,
            )
        except (SensorRejected, ValueError):
            rejected += 1
            continue
        no_contact += estimate.status.value == "no_contact"
        stamps.append(int(stamp))
        positions.append(estimate.position)
        quaternions.append(estimate.quaternion_xyzw)
        velocities.append(estimate.linear_velocity_body)
    trajectory = Trajectory(
        stamp_ns=np.array(stamps, dtype=np.int64),
        position=np.array(positions).reshape(-1, 3),
        quaternion_xyzw=np.array(quaternions).reshape(-1, 4),
        linear_velocity_body=np.array(velocities).reshape(-1, 3),
    )
    return ReplayResult(
        estimate=trajectory,
        status=ReplayStatus.SAMPLES_REJECTED if rejected else ReplayStatus.OK,
        rejected_ticks=rejected,
        no_contact_ticks=int(no_contact),
    )


# --------------------------------------------------------------------------- metrics
def walking_start_s(plans: PlanLog) -> float | None:
    """Sim time (s) of the first gait plan with a non-zero velocity command, None if none."""
    moving = np.flatnonzero(np.any(np.abs(plans.command) > WALKING_COMMAND_THRESHOLD, axis=1))
    if moving.size == 0:
        return None
    return convert.seconds(int(plans.stamp_ns[moving[0]]))


def roll_pitch_yaw(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """(N, 3) ZYX Euler angles roll, pitch, yaw (rad) of (N, 4) xyzw quaternions."""
    quats = np.asarray(quaternion_xyzw, dtype=float).reshape(-1, 4)
    yaw_pitch_roll = Rotation.from_quat(quats).as_euler("ZYX")
    return yaw_pitch_roll[:, ::-1]


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to (−π, π], rad."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def _rms(values: np.ndarray, axis: int | None = None) -> np.ndarray:
    return np.sqrt(np.mean(np.square(values), axis=axis))


def _common(a: Trajectory, b: Trajectory, t_from_s: float | None) -> tuple[np.ndarray, ...]:
    """Indices into ``a`` and ``b`` of their common stamps at or after ``t_from_s``."""
    common, ia, ib = np.intersect1d(a.stamp_ns, b.stamp_ns, assume_unique=True, return_indices=True)
    if t_from_s is not None:
        keep = common >= convert.seconds_to_ns(max(t_from_s, 0.0))
        common, ia, ib = common[keep], ia[keep], ib[keep]
    return common, ia, ib


def compute_metrics(
    estimate: Trajectory, truth: Trajectory, t_from_s: float | None = None
) -> TrackingMetrics:
    """Error of ``estimate`` against ``truth`` over their common stamps at or after
    ``t_from_s`` (s; None: all). Raises ``ValueError`` if fewer than 2 stamps are common."""
    common, ie, it = _common(estimate, truth, t_from_s)
    if common.size < 2:
        raise ValueError(
            f"estimate and truth share {common.size} stamps"
            + (f" after t = {t_from_s} s" if t_from_s is not None else "")
            + "; need at least 2"
        )
    v_err = estimate.linear_velocity_body[ie] - truth.linear_velocity_body[it]
    p_est, p_true = estimate.position[ie], truth.position[it]
    displacement_error = (p_est[-1, :2] - p_est[0, :2]) - (p_true[-1, :2] - p_true[0, :2])
    angle_err = _wrap(
        roll_pitch_yaw(estimate.quaternion_xyzw[ie]) - roll_pitch_yaw(truth.quaternion_xyzw[it])
    )
    axes = _rms(v_err, axis=0)
    return TrackingMetrics(
        n_samples=int(common.size),
        t_start_s=convert.seconds(int(common[0])),
        t_end_s=convert.seconds(int(common[-1])),
        velocity_rmse_m_s=float(np.sqrt(np.mean(np.sum(np.square(v_err), axis=1)))),
        velocity_rmse_axes_m_s=(float(axes[0]), float(axes[1]), float(axes[2])),
        height_rmse_m=float(_rms(p_est[:, 2] - p_true[:, 2])),
        xy_drift_end_m=float(np.linalg.norm(displacement_error)),
        distance_travelled_m=float(np.sum(np.linalg.norm(np.diff(p_true[:, :2], axis=0), axis=1))),
        roll_rmse_rad=float(_rms(angle_err[:, 0])),
        pitch_rmse_rad=float(_rms(angle_err[:, 1])),
    )


def compare_estimates(
    a: Trajectory, b: Trajectory, t_from_s: float | None = None
) -> EstimateDifference:
    """Largest difference between estimates ``a`` and ``b`` over their common stamps at or
    after ``t_from_s`` (s; None: all), see ``EstimateDifference``. Raises ``ValueError`` if
    they share no such stamp."""
    common, ia, ib = _common(a, b, t_from_s)
    if common.size == 0:
        raise ValueError("the two estimates share no stamp")
    pa, pb = a.position[ia].copy(), b.position[ib].copy()
    pa[:, :2] -= pa[0, :2]
    pb[:, :2] -= pb[0, :2]
    relative = Rotation.from_quat(a.quaternion_xyzw[ia]).inv() * Rotation.from_quat(
        b.quaternion_xyzw[ib]
    )
    return EstimateDifference(
        n_samples=int(common.size),
        max_position_m=float(np.max(np.abs(pa - pb))),
        max_velocity_m_s=float(
            np.max(np.abs(a.linear_velocity_body[ia] - b.linear_velocity_body[ib]))
        ),
        max_orientation_rad=float(np.max(relative.magnitude())),
    )


# --------------------------------------------------------------------------- report
def replay_report(
    recording: Recording,
    result: ReplayResult,
    walking_from_s: float | None = None,
) -> dict:
    """All metrics as a JSON-ready dict: offline and recorded estimates, whole run and walking
    part (from ``walking_from_s`` s, default the first non-zero plan command; absent if none),
    and the offline-vs-recorded difference (None without ``/state_estimate``), over all ticks
    and from ``SETTLING_TIME_S`` after the first one (a bag cut from a longer run starts the
    offline filter afresh where the live one had history: expect a short start-up transient)."""
    walk_from = walking_start_s(recording.plans) if walking_from_s is None else walking_from_s

    def score(estimate: Trajectory) -> dict:
        scores = {"whole": compute_metrics(estimate, recording.truth).as_dict(), "walking": None}
        if walk_from is not None:
            try:
                scores["walking"] = compute_metrics(estimate, recording.truth, walk_from).as_dict()
            except ValueError:
                scores["walking"] = None  # the command came too late to score anything after it
        return scores

    recorded = recording.recorded_estimate
    difference = settled = None
    if recorded is not None:
        difference = compare_estimates(result.estimate, recorded).as_dict()
        first_tick_s = convert.seconds(int(recording.sensors.stamp_ns[0]))
        try:
            settled = compare_estimates(
                result.estimate, recorded, first_tick_s + SETTLING_TIME_S
            ).as_dict()
        except ValueError:
            settled = None  # the bag is shorter than the settling time
    return {
        "bag": recording.path,
        "velocity_frame": "base_link",
        "ticks": len(recording.sensors),
        "fused_ticks": len(result.estimate),
        "status": result.status.value,
        "rejected_ticks": result.rejected_ticks,
        "no_contact_ticks": result.no_contact_ticks,
        "skipped_messages": recording.skipped_messages,
        "plans": len(recording.plans),
        "walking_from_s": walk_from,
        "offline": score(result.estimate),
        "recorded": score(recorded) if recorded is not None else None,
        "first_tick_s": convert.seconds(int(recording.sensors.stamp_ns[0])),
        "offline_vs_recorded": difference,
        "offline_vs_recorded_settled": settled,
        "settling_time_s": SETTLING_TIME_S,
    }


_TABLE_ROWS = (
    ("velocity RMSE [m/s] (base_link)", "velocity_rmse_m_s", 1.0),
    ("  vx / vy / vz RMSE [m/s]", "velocity_rmse_axes_m_s", 1.0),
    ("height RMSE [mm]", "height_rmse_m", 1e3),
    ("xy drift at end [mm]", "xy_drift_end_m", 1e3),
    ("distance travelled [m]", "distance_travelled_m", 1.0),
    ("roll RMSE [deg]", "roll_rmse_rad", math.degrees(1.0)),
    ("pitch RMSE [deg]", "pitch_rmse_rad", math.degrees(1.0)),
)


def format_report(report: dict) -> str:
    """A human-readable table of ``replay_report``'s dict."""
    columns = [("offline", "whole"), ("offline", "walking")]
    if report["recorded"] is not None:
        columns += [("recorded", "whole"), ("recorded", "walking")]
    cells = {c: (report[c[0]] or {}).get(c[1]) for c in columns}
    lines = [
        f"bag: {report['bag']}",
        f"ticks: {report['ticks']} ({report['fused_ticks']} fused, {report['rejected_ticks']} "
        f"rejected, {report['no_contact_ticks']} without a trusted stance foot); "
        f"gait plans: {report['plans']}; skipped messages: {report['skipped_messages']}",
        "walking part: "
        + (
            f"from t = {report['walking_from_s']:.3f} s"
            if report["walking_from_s"] is not None
            else "none (no velocity command in the gait plans)"
        ),
        "",
        f"{'':34s}" + "".join(f"{a + ' ' + b:>22s}" for a, b in columns),
    ]
    for label, key, scale in _TABLE_ROWS:
        row = f"{label:34s}"
        for column in columns:
            metrics = cells[column]
            if metrics is None:
                row += f"{'-':>22s}"
            elif isinstance(metrics[key], (list, tuple)):
                row += f"{' / '.join(f'{v * scale:.3f}' for v in metrics[key]):>22s}"
            else:
                row += f"{metrics[key] * scale:>22.4f}"
        lines.append(row)
    row = f"{'interval [s]':34s}"
    for column in columns:
        metrics = cells[column]
        text = "-" if metrics is None else f"{metrics['t_start_s']:.3f}..{metrics['t_end_s']:.3f}"
        row += f"{text:>22s}"
    lines.append(row)
    if report["offline_vs_recorded"] is not None:
        lines.append("")
        lines.append("offline vs recorded /state_estimate (xy relative to the first tick):")
        for label, diff in (
            ("all ticks", report["offline_vs_recorded"]),
            (
                f"from first tick + {report['settling_time_s']} s",
                report["offline_vs_recorded_settled"],
            ),
        ):
            if diff is not None:
                lines.append(
                    f"  {label} ({diff['n_samples']} ticks): max |Δp| {diff['max_position_m']:.3g}"
                    f" m, max |Δv| {diff['max_velocity_m_s']:.3g} m/s, max rotation "
                    f"{diff['max_orientation_rad']:.3g} rad"
                )
        if report["first_tick_s"] > 0.0:
            lines.append(
                f"  (the bag starts at t = {report['first_tick_s']:.3f} s: the offline filter "
                "starts afresh there, the live one had history)"
            )
    return "\n".join(lines)


def plot_replay(
    path: str | Path,
    truth: Trajectory,
    offline: Trajectory,
    recorded: Trajectory | None = None,
) -> Path:
    """Write a PNG of estimate vs truth over time: x, y, z (m), vx, vy, vz (m/s, base_link),
    roll, pitch (deg). Estimate xy is shifted to the truth's xy at the first common stamp
    (odom starts at the reset point). Returns the path written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    series = [("truth", truth, "k", 2.0, "-")]
    series.append(("offline", offline, "tab:blue", 1.4, "-"))
    if recorded is not None:
        series.append(("recorded", recorded, "tab:orange", 1.0, "--"))
    fig, axes = plt.subplots(4, 2, figsize=PLOT_SIZE_IN, sharex=True)
    panels = (
        ("x [m]", lambda tr: tr.position[:, 0]),
        ("y [m]", lambda tr: tr.position[:, 1]),
        ("z [m]", lambda tr: tr.position[:, 2]),
        ("vx body [m/s]", lambda tr: tr.linear_velocity_body[:, 0]),
        ("vy body [m/s]", lambda tr: tr.linear_velocity_body[:, 1]),
        ("vz body [m/s]", lambda tr: tr.linear_velocity_body[:, 2]),
        ("roll [deg]", lambda tr: np.degrees(roll_pitch_yaw(tr.quaternion_xyzw)[:, 0])),
        ("pitch [deg]", lambda tr: np.degrees(roll_pitch_yaw(tr.quaternion_xyzw)[:, 1])),
    )
    for label, trajectory, colour, width, style in series:
        shown = trajectory
        if trajectory is not truth and len(trajectory):
            common, ie, it = _common(trajectory, truth, None)
            if common.size:
                offset = np.zeros(3)
                offset[:2] = truth.position[it[0], :2] - trajectory.position[ie[0], :2]
                shown = dataclasses.replace(trajectory, position=trajectory.position + offset)
        for ax, (_, value) in zip(axes.ravel(), panels, strict=True):
            ax.plot(
                shown.t, value(shown), color=colour, linewidth=width, linestyle=style, label=label
            )
    for ax, (title, _) in zip(axes.ravel(), panels, strict=True):
        ax.set_ylabel(title)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("sim time [s]")
    axes[0, 0].legend(loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=PLOT_DPI)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- config overrides
def _parse_value(text: str, current: object, key: str) -> object:
    if isinstance(current, bool):
        lowered = text.strip().lower()
        if lowered in ("true", "1", "yes"):
            return True
        if lowered in ("false", "0", "no"):
            return False
        raise ValueError(f"--config-override {key}: expected true/false, got {text!r}")
    if isinstance(current, int):
        try:
            return int(text)
        except ValueError as exc:
            raise ValueError(f"--config-override {key}: expected an integer, got {text!r}") from exc
    if isinstance(current, float):
        try:
            return float(text)
        except ValueError as exc:
            raise ValueError(f"--config-override {key}: expected a number, got {text!r}") from exc
    raise ValueError(f"--config-override {key}: cannot set a {type(current).__name__} field")


def _override(config: object, path: list[str], text: str, key: str) -> object:
    names = [f.name for f in dataclasses.fields(config)]  # type: ignore[arg-type]
    if path[0] not in names:
        raise ValueError(f"--config-override {key}: unknown field {path[0]!r} (one of {names})")
    current = getattr(config, path[0])
    if len(path) == 1:
        if dataclasses.is_dataclass(current):
            raise ValueError(f"--config-override {key}: {path[0]} is a group; name a field in it")
        value = _parse_value(text, current, key)
    elif dataclasses.is_dataclass(current):
        value = _override(current, path[1:], text, key)
    else:
        raise ValueError(f"--config-override {key}: {path[0]} has no field {path[1]!r}")
    return dataclasses.replace(config, **{path[0]: value})  # type: ignore[type-var]


def apply_config_overrides(
    config: StateEstimatorConfig, overrides: Sequence[str]
) -> StateEstimatorConfig:
    """``config`` with each ``key=value`` of ``overrides`` applied; nested fields by dotted
    key (``base.accel_noise_density=0.5``, ``rolling_feet=false``). ``ValueError`` naming the
    key on an unknown field or a bad value (the configs' own validation included)."""
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(
                f"--config-override {item!r}: expected key=value (put BAG before the overrides)"
            )
        config = _override(config, key.split("."), text, key)  # type: ignore[assignment]
    return config


# --------------------------------------------------------------------------- command line
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m solo_estimator.replay",
        description=(
            "Re-run the state estimator offline on a recording's /joint_states + /imu\n"
            "(contact trust from the previous tick's /gait/plan, as the live node does) and\n"
            "print its error against /sim/ground_truth next to the error of the recorded\n"
            "/state_estimate, for the whole run and for the walking part, and the largest\n"
            "offline-vs-recorded difference.\n\n"
            "Metrics: base velocity RMSE in base_link (the Odometry twist convention), height\n"
            "RMSE, xy drift at the end (error of the displacement over the interval: odom\n"
            "starts at the reset point), roll and pitch RMSE (ZYX Euler angles)."
        ),
        epilog=(
            "examples:\n"
            "  python -m solo_estimator.replay bags/trot.mcap --plot /tmp/trot.png\n"
            "  python -m solo_estimator.replay bags/trot.mcap --json "
            "--config-override base.accel_noise_density=0.5 rolling_feet=false\n"
            "Put BAG before --config-override (which takes several values).\n"
            "exit status: 0 ok, 2 missing/unusable bag or bad option."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("bag", type=Path, help="MCAP recording (rosbag2 layout, CDR)")
    parser.add_argument("--plot", type=Path, metavar="OUT.png", help="write a PNG of the run")
    parser.add_argument(
        "--json",
        action="store_true",
        help="print the metrics as one JSON object on the last stdout line",
    )
    parser.add_argument(
        "--config-override",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="StateEstimatorConfig field to change; dotted for the stage configs "
        "(base.*, orientation.*, joint_filter.*). Repeatable.",
    )
    parser.add_argument(
        "--walking-from",
        type=float,
        metavar="SECONDS",
        help="start of the walking part [s sim time] (default: the first non-zero command "
        "in /gait/plan)",
    )
    parser.add_argument(
        "--control-period",
        type=float,
        default=DEFAULT_CONTROL_PERIOD_S,
        metavar="SECONDS",
        help=f"the node's control period [s] (default {DEFAULT_CONTROL_PERIOD_S})",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        config = apply_config_overrides(StateEstimatorConfig(), args.config_override)
        recording = load_recording(args.bag)
        result = run_estimator(recording, config, args.control_period)
        if len(result.estimate) < 2:
            raise ReplayInputError(f"{args.bag}: the estimator fused fewer than 2 ticks")
        report = replay_report(recording, result, args.walking_from)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT_ERROR
    print(format_report(report))
    if args.plot is not None:
        try:
            written = plot_replay(
                args.plot, recording.truth, result.estimate, recording.recorded_estimate
            )
        except OSError as exc:
            print(f"error: cannot write {args.plot}: {exc}", file=sys.stderr)
            return EXIT_INPUT_ERROR
        print(f"plot written to {written}")
    if args.json:
        print(json.dumps(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
