"""Joint speed governor: the last stage of the command mux, before the torque clip.

A joint faster than ``speed_limit`` gets no torque that speeds it up further, and at least
``damping · (|q̇| − speed_limit)`` of torque against its motion; slower joints are untouched.

Why: on a light leg a torque held for a few ticks is a whip. The knee's inertia with the
reflected rotor is about 6e-4 kg m², so the 2.7 Nm limit accelerates it by 4500 rad/s² and a
command held for 20 ms (late commands under realtime load) adds 90 rad/s. In realtime soaks
and in their lockstep models (late commands, lost messages), knees of swing legs and of stance
legs that had lost the floor reached 60–190 rad/s, beyond the motors' 80 rad/s; the MPC and
the swing law each answered with more torque at the limit, and the robot fell. A trot never
needs such speeds: the largest joint speed in lockstep trots was 22 rad/s in the demo and
28 rad/s at 1.5 m/s, so the default limit of 40 rad/s leaves every normal tick alone. (The
MJCF has no torque-speed envelope; the real drives also stop at 80 rad/s through their
safety limit.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solo_mpc._checks import joint_torques_and
from solo_msgs_py.robot import JOINT_VELOCITY_LIMIT


@dataclass(frozen=True)
class SpeedGovernorConfig:
    """``speed_limit`` rad/s above which a joint is governed (``inf``: off); ``damping``
    Nm s/rad of braking per rad/s above the limit."""

    speed_limit: float = 0.5 * JOINT_VELOCITY_LIMIT  # rad/s above which a joint is braked
    damping: float = 0.05  # Nm s/rad of braking per rad/s above the limit

    def __post_init__(self) -> None:
        for name in ("speed_limit", "damping"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not math.isfinite(self.damping):
            raise ValueError(f"damping must be finite, got {self.damping!r}")


def govern_joint_speeds(
    torques: np.ndarray, joint_velocities: np.ndarray, config: SpeedGovernorConfig
) -> np.ndarray:
    """The torques (12,) Nm with every joint faster than ``config.speed_limit`` braked: its
    torque along its motion is at most ``−damping · (|q̇| − limit)`` (the controller's own
    braking is kept when stronger). ``joint_velocities`` (12,) rad/s. Returns a new array."""
    tau, dq = joint_torques_and(torques, joint_velocities, "joint_velocities")
    out = tau.copy()
    over = np.abs(dq) - config.speed_limit
    fast = over > 0.0
    if fast.any():
        direction = np.sign(dq[fast])
        along = out[fast] * direction  # > 0: the torque speeds the joint up
        out[fast] = direction * np.minimum(along, -config.damping * over[fast])
    return out
