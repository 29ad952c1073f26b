"""Codecs of the internal labelled-vector topics ``gait/plan`` and ``stance/forces``.

Both travel as ``sensor_msgs/JointState`` with ``name`` = one label per value and ``position`` =
the values (see :func:`solo_msgs_py.convert.labelled_vector_to_msg`). Labels are built here and
only here, so a bag is self-describing and a reader never depends on positions.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from sensor_msgs.msg import JointState

from solo_msgs_py.convert import (
    as_array,
    as_flags,
    as_scalar,
    as_vector,
    decoded_once,
    joint_state_fields,
    labelled_vector_from_msg,
    labelled_vector_to_cdr,
    labelled_vector_to_msg,
)
from solo_msgs_py.robot import LEGS

if TYPE_CHECKING:
    from solo_gait.planner import GaitPlan

N_LEGS = len(LEGS)
_PER_LEG_SCALARS = ("phase", "in_stance", "stance_progress", "swing_progress", "time_to_switch")
_PER_LEG_VECTORS = ("foot_position_ref", "foot_velocity_ref", "foot_acceleration_ref", "foothold")
_SCALARS = ("horizon_dt", "body_height", "step_period", "duty_factor", "swing_height")
_COMMAND = ("cmd/vx", "cmd/vy", "cmd/wz")
_XYZ = ("x", "y", "z")
# The base vertical curve of each leg's swing (solo_gait.swing_trajectory.VerticalCurve, with the
# time since lift-off at the plan's stamp instead of the lift-off time), after the schedule:
# plans recorded before round 14 end with the schedule and still decode (without the curve).
_SWING_CURVE = ("elapsed", "duration", "z0", "z1", "bump")
SWING_CURVE_LABELS: tuple[str, ...] = tuple(
    f"{leg}/swing_curve/{c}" for leg in LEGS for c in _SWING_CURVE
) + ("touchdown_velocity",)
# Last of all (round 19): s from the plan's stamp to the gait node's next plan, 0 for "the next
# tick". Plans recorded before it end with the swing curve and still decode (as 0).
NEXT_PLAN_LABEL = "next_plan_in"


def gait_plan_labels(horizon_steps: int) -> list[str]:
    """Labels of a ``gait/plan`` vector whose contact schedule has ``horizon_steps`` rows."""
    labels = list(_SCALARS) + list(_COMMAND)
    for leg in LEGS:
        labels += [f"{leg}/{s}" for s in _PER_LEG_SCALARS]
        labels += [f"{leg}/{v}/{a}" for v in _PER_LEG_VECTORS for a in _XYZ]
    labels += [f"schedule/k{k:02d}/{leg}" for k in range(horizon_steps) for leg in LEGS]
    return labels + list(SWING_CURVE_LABELS) + [NEXT_PLAN_LABEL]


@dataclass(frozen=True)
class GaitPlanData:
    """One tick of the gait scheduler.

    - ``phase``, ``stance_progress``, ``swing_progress``: (4,) in [0, 1], leg order;
    - ``in_stance``: (4,) bool; ``time_to_switch``: (4,) s until the next lift-off/touchdown;
    - ``contact_schedule``: (K, 4) bool, stance flags at ``t + k * horizon_dt``;
    - ``foot_position_ref``/``foot_velocity_ref``/``foot_acceleration_ref``: (4, 3) world frame,
      m, m/s, m/s² (stance legs: their stance point and zeros); ``foothold``: (4, 3) world, m;
    - ``command``: (3,) vx, vy [m/s] in the heading frame, wz [rad/s];
    - ``body_height`` [m], ``step_period`` [s], ``duty_factor`` [-], ``swing_height`` [m];
    - ``swing_curve``: (4, 5) per leg the base vertical curve of its swing: s since lift-off at
      ``stamp_ns``, duration [s], lift-off height z0, target height z1 and bump [m]
      (:class:`solo_gait.swing_trajectory.VerticalCurve`); a zero duration (stance legs, and
      plans recorded without it, decoded as None) means none; ``touchdown_velocity`` [m/s] of
      the swing curves;
    - ``next_plan_in`` [s]: when the gait node's next plan is due, after ``stamp_ns``; 0 for
      the next tick. A gait node that plans every few ticks (its ``plan_period``) leaves the
      ticks in between to this plan, carried forward (:func:`plan_serves_until`).
    """

    stamp_ns: int
    phase: np.ndarray
    in_stance: np.ndarray
    stance_progress: np.ndarray
    swing_progress: np.ndarray
    time_to_switch: np.ndarray
    contact_schedule: np.ndarray
    horizon_dt: float
    foot_position_ref: np.ndarray
    foot_velocity_ref: np.ndarray
    foot_acceleration_ref: np.ndarray
    foothold: np.ndarray
    command: np.ndarray
    body_height: float
    step_period: float
    duty_factor: float
    swing_height: float
    swing_curve: np.ndarray | None = None
    touchdown_velocity: float = 0.0
    next_plan_in: float = 0.0

    @property
    def horizon_steps(self) -> int:
        return int(self.contact_schedule.shape[0])


def plan_serves_until(plan: GaitPlanData) -> int:
    """The stamp [ns] of the gait node's next plan after ``plan``: every tick before it takes
    ``plan`` (carried forward) as the newest one. A plan of every tick serves only its own."""
    return plan.stamp_ns + round(plan.next_plan_in * 1e9)


def gait_plan_data(
    plan: GaitPlan,
    stamp_ns: int,
    *,
    horizon_dt: float,
    command: np.ndarray,
    body_height: float,
    swing_height: float,
    next_plan_in: float = 0.0,
) -> GaitPlanData:
    """The message content of one ``solo_gait.planner.GaitPlan`` (the gait node's, and the test
    fixtures' plans of an ideal trot): the planner's state and references, a leg without a
    switch ahead (``inf``: held standing) with ``time_to_switch`` -1, and the tick's command,
    body height and swing height, which the planner's output does not hold, and when the next
    plan is due (``next_plan_in`` s after this one; 0: the next tick)."""
    state = plan.state
    return GaitPlanData(
        stamp_ns=stamp_ns,
        phase=state.phase,
        in_stance=state.in_stance,
        stance_progress=state.stance_progress,
        swing_progress=state.swing_progress,
        time_to_switch=np.where(np.isfinite(state.time_to_switch), state.time_to_switch, -1.0),
        contact_schedule=plan.contact_schedule,
        horizon_dt=horizon_dt,
        foot_position_ref=plan.foot_position_ref,
        foot_velocity_ref=plan.foot_velocity_ref,
        foot_acceleration_ref=plan.foot_acceleration_ref,
        foothold=plan.footholds,
        command=command,
        body_height=body_height,
        step_period=state.step_period,
        duty_factor=state.duty_factor,
        swing_height=swing_height,
        swing_curve=plan.swing_curves,
        touchdown_velocity=plan.touchdown_velocity,
        next_plan_in=next_plan_in,
    )


def gait_plan_to_msg(plan: GaitPlanData) -> JointState:
    return labelled_vector_to_msg(*_gait_plan_vector(plan))


def gait_plan_to_cdr(plan: GaitPlanData) -> bytes:
    """:func:`gait_plan_to_msg`, serialized (see :mod:`solo_msgs_py.cdr`)."""
    return labelled_vector_to_cdr(*_gait_plan_vector(plan))


def _gait_plan_vector(plan: GaitPlanData) -> tuple[int, tuple[str, ...], np.ndarray]:
    """(stamp_ns, labels, values) of the plan's labelled vector."""
    schedule = as_flags(plan.contact_schedule, "contact_schedule")
    if schedule.ndim != 2 or schedule.shape[1] != N_LEGS or schedule.shape[0] < 1:
        raise ValueError(f"contact_schedule: expected shape (K, 4), got {schedule.shape}")
    scalars = [as_scalar(getattr(plan, name), name) for name in _SCALARS]
    command = as_vector(plan.command, 3, "command")
    per_leg_scalars = {
        "phase": as_vector(plan.phase, N_LEGS, "phase"),
        "in_stance": as_flags(plan.in_stance, "in_stance").astype(float),
        "stance_progress": as_vector(plan.stance_progress, N_LEGS, "stance_progress"),
        "swing_progress": as_vector(plan.swing_progress, N_LEGS, "swing_progress"),
        "time_to_switch": as_vector(plan.time_to_switch, N_LEGS, "time_to_switch"),
    }
    if per_leg_scalars["in_stance"].shape != (N_LEGS,):
        raise ValueError("in_stance: expected 4 flags")
    per_leg_vectors = {
        name: as_array(getattr(plan, name), (N_LEGS, 3), name) for name in _PER_LEG_VECTORS
    }
    # One row per leg, in label order: the per-leg scalars, then x y z of each vector.
    scalars_by_leg = np.array([per_leg_scalars[s] for s in _PER_LEG_SCALARS]).T  # (4, 5)
    legs = np.concatenate(
        [scalars_by_leg] + [per_leg_vectors[v] for v in _PER_LEG_VECTORS], axis=1
    )  # (4, 17)
    if plan.swing_curve is None:
        curve = np.zeros((N_LEGS, len(_SWING_CURVE)))
    else:
        curve = as_array(plan.swing_curve, (N_LEGS, len(_SWING_CURVE)), "swing_curve")
    touchdown_velocity = as_scalar(plan.touchdown_velocity, "touchdown_velocity")
    next_plan_in = as_scalar(plan.next_plan_in, NEXT_PLAN_LABEL)
    if next_plan_in < 0.0:
        raise ValueError(f"{NEXT_PLAN_LABEL}: must be >= 0 s, got {next_plan_in}")
    values = np.concatenate(
        (
            scalars,
            command,
            legs.ravel(),
            schedule.ravel(),
            curve.ravel(),
            [touchdown_velocity, next_plan_in],
        )
    )  # float64
    return plan.stamp_ns, _labels_tuple(schedule.shape[0]), values


@functools.cache
def _labels_tuple(horizon_steps: int) -> tuple[str, ...]:
    return tuple(gait_plan_labels(horizon_steps))


@functools.cache
def _labels_as_recorded(horizon_steps: int, with_curve: bool, with_next: bool) -> tuple[str, ...]:
    """The labels of a plan as written by this code (both True), or as recorded before the
    swing curve (round 14) or ``next_plan_in`` (round 19) were added."""
    labels = _labels_tuple(horizon_steps)
    if not with_curve:
        labels = tuple(label for label in labels if label not in SWING_CURVE_LABELS)
    return labels if with_next else labels[:-1]


_N_HEAD = len(_SCALARS) + len(_COMMAND)
_N_PER_LEG = len(_PER_LEG_SCALARS) + 3 * len(_PER_LEG_VECTORS)


def gait_plan_from_msg(msg: JointState) -> GaitPlanData:
    """Decode ``gait/plan``; ``ValueError`` naming the field on a malformed message.

    Labels in the order :func:`gait_plan_labels` writes them take a fast path (one slice per
    field); any other order is reordered by name first.
    """
    names = msg.name
    n_curve = len(SWING_CURVE_LABELS)
    last = SWING_CURVE_LABELS[-1]
    # Each optional group is looked for where this code writes it first (the last labels).
    with_next = bool(names) and (names[-1] == NEXT_PLAN_LABEL or NEXT_PLAN_LABEL in names)
    n_next = 1 if with_next else 0
    with_curve = (len(names) > n_next and names[-1 - n_next] == last) or last in names
    n_schedule = (
        len(names) - _N_HEAD - N_LEGS * _N_PER_LEG - (n_curve if with_curve else 0) - n_next
    )
    if n_schedule < N_LEGS or n_schedule % N_LEGS:
        raise ValueError(
            f"gait/plan.name: {n_schedule} schedule labels, not a multiple of 4 (and > 0)"
        )
    horizon = n_schedule // N_LEGS
    labels = _labels_as_recorded(horizon, with_curve, with_next)
    stamp_ns, values = labelled_vector_from_msg(msg, labels, "gait/plan")
    swing_curve, touchdown_velocity, next_plan_in = None, 0.0, 0.0
    if with_next:
        next_plan_in = float(values[-1])
        if next_plan_in < 0.0:
            raise ValueError(f"gait/plan.{NEXT_PLAN_LABEL}: must be >= 0 s, got {next_plan_in}")
        values = values[:-1]
    if with_curve:
        swing_curve = values[-n_curve:-1].reshape(N_LEGS, len(_SWING_CURVE))
        touchdown_velocity = float(values[-1])
        values = values[:-n_curve]
    head = values[:_N_HEAD]
    legs = values[_N_HEAD : _N_HEAD + N_LEGS * _N_PER_LEG].reshape(N_LEGS, _N_PER_LEG)
    n_scalars = len(_PER_LEG_SCALARS)
    vectors = legs[:, n_scalars:].reshape(N_LEGS, len(_PER_LEG_VECTORS), 3)
    schedule = values[_N_HEAD + N_LEGS * _N_PER_LEG :].reshape(horizon, N_LEGS)
    return GaitPlanData(
        stamp_ns=stamp_ns,
        phase=legs[:, 0].copy(),
        in_stance=legs[:, 1] > 0.5,
        stance_progress=legs[:, 2].copy(),
        swing_progress=legs[:, 3].copy(),
        time_to_switch=legs[:, 4].copy(),
        contact_schedule=schedule > 0.5,
        horizon_dt=float(head[0]),
        foot_position_ref=vectors[:, 0].copy(),
        foot_velocity_ref=vectors[:, 1].copy(),
        foot_acceleration_ref=vectors[:, 2].copy(),
        foothold=vectors[:, 3].copy(),
        command=head[len(_SCALARS) :].copy(),
        body_height=float(head[1]),
        step_period=float(head[2]),
        duty_factor=float(head[3]),
        swing_height=float(head[4]),
        swing_curve=swing_curve,
        touchdown_velocity=touchdown_velocity,
        next_plan_in=next_plan_in,
    )


@decoded_once
def gait_plan_from_cdr(data: bytes) -> GaitPlanData:
    """:func:`gait_plan_from_msg` of a serialized plan (a raw subscription's bytes)."""
    return gait_plan_from_msg(joint_state_fields(data))


# --------------------------------------------------------------------------- stance forces
STANCE_FORCE_LABELS: tuple[str, ...] = tuple(f"{leg}/f{a}" for leg in LEGS for a in _XYZ) + (
    "mpc/status",
    "mpc/solve_time_ms",
    "mpc/used_fallback",
)
MPC_STATUS_CODES = {"solved": 0.0, "fallback": 1.0, "stand": 2.0}
SOLVE_TIME_NOT_MEASURED = -1.0  # solve_time_ms of a lockstep run (see solo_mpc.node)


@dataclass(frozen=True)
class StanceForcesData:
    """Ground reaction forces (4, 3) [N, world frame] the stance node applies, and MPC status.

    ``solve_time_ms``: wall time of the tick's stance computation [ms], or
    :data:`SOLVE_TIME_NOT_MEASURED` (-1) where it was not measured (lockstep, by default).
    """

    stamp_ns: int
    forces: np.ndarray
    status: float
    solve_time_ms: float
    used_fallback: bool


def stance_forces_to_msg(data: StanceForcesData) -> JointState:
    return labelled_vector_to_msg(*_stance_forces_vector(data))


def stance_forces_to_cdr(data: StanceForcesData) -> bytes:
    """:func:`stance_forces_to_msg`, serialized."""
    return labelled_vector_to_cdr(*_stance_forces_vector(data))


def _stance_forces_vector(data: StanceForcesData) -> tuple[int, tuple[str, ...], np.ndarray]:
    forces = as_array(data.forces, (N_LEGS, 3), "forces")
    mpc = [  # mpc/status, mpc/solve_time_ms, mpc/used_fallback
        as_scalar(data.status, "status"),
        as_scalar(data.solve_time_ms, "solve_time_ms"),
        1.0 if data.used_fallback else 0.0,
    ]
    values = np.concatenate((forces.ravel(), mpc))
    return data.stamp_ns, STANCE_FORCE_LABELS, values


def stance_forces_from_msg(msg: JointState) -> StanceForcesData:
    stamp, values = labelled_vector_from_msg(msg, STANCE_FORCE_LABELS, "stance/forces")
    return StanceForcesData(
        stamp_ns=stamp,
        forces=values[: 3 * N_LEGS].reshape(N_LEGS, 3),
        status=float(values[-3]),
        solve_time_ms=float(values[-2]),
        used_fallback=bool(values[-1] > 0.5),
    )
