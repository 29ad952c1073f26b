"""Knee branch guard: a virtual joint limit that keeps every knee bent the way it stands.

Solo-12's knees can pass through the straight leg and bend the other way; the controllers here
assume the standing branch (front knees negative, hind knees positive) in their IK and stance
mapping. A knee that is bent less than ``min_bend`` on its own side (or is on the wrong side)
gets at least ``stiffness · (min_bend − bend)`` of torque back toward its side.

Why: when a stance foot does not touch the floor (a late touchdown under realtime delays),
the MPC's τ = −Jᵀf pushes it down and the leg extends with nothing to stop it. In a 5-minute
realtime soak a hind knee went 1.22 → 0.60 → −0.13 → −1.13 rad in 54 ms, the foot rose to
15 cm and the robot fell over it. Lockstep trots never bend a knee less than 1.2 rad (demo
1.43, 1.5 m/s 1.22), so the default 0.5 rad leaves them untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solo_mpc._checks import joint_torques_and
from solo_msgs_py.robot import JOINTS_PER_LEG, N_JOINTS, STANDING_JOINT_POSITIONS

KNEES = np.arange(JOINTS_PER_LEG - 1, N_JOINTS, JOINTS_PER_LEG)  # KFE of FL, FR, HL, HR
KNEE_SIDE = np.sign(STANDING_JOINT_POSITIONS[KNEES])  # -1 front, +1 hind


@dataclass(frozen=True)
class KneeGuardConfig:
    """``min_bend`` rad of knee bend on its standing side below which the guard acts (``0``:
    off); ``stiffness`` Nm/rad of the virtual limit."""

    min_bend: float = 0.5  # rad of knee bend below which the guard acts (0: off)
    stiffness: float = 5.0  # Nm/rad of the virtual limit

    def __post_init__(self) -> None:
        for name in ("min_bend", "stiffness"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")


def guard_knee_branch(
    torques: np.ndarray, joint_positions: np.ndarray, config: KneeGuardConfig
) -> np.ndarray:
    """The torques (12,) Nm with every knee bent less than ``config.min_bend`` on its side
    pushed back by at least ``stiffness · (min_bend − bend)`` (a stronger push of the
    controller's own is kept). ``joint_positions`` (12,) rad. Returns a new array."""
    tau, q = joint_torques_and(torques, joint_positions, "joint_positions")
    out = tau.copy()
    if config.min_bend == 0.0:
        return out  # off (a flipped knee stays unguarded too)
    bend = q[KNEES] * KNEE_SIDE  # > 0: bent on the standing side
    short = config.min_bend - bend
    low = short > 0.0
    if low.any():
        knees, side = KNEES[low], KNEE_SIDE[low]
        toward_side = out[knees] * side
        out[knees] = side * np.maximum(toward_side, config.stiffness * short[low])
    return out
