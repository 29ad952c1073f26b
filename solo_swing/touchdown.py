"""Early touchdown: a swing foot that reaches the ground before its planned touchdown stays down.

The swing trajectory ends on the foothold at the planned touchdown time. A foot that gets
there early (it overshot on the way down, the ground is higher than planned, or the commands
reach the motors late) would otherwise be pulled back up to its reference, which is still
above the ground, and bounce: in realtime runs such a foot was still in the air when the plan
made it a stance foot, and the trot lost its diagonal support. This is the "early contact"
handling of the field's stacks, with the contact detected geometrically: late in the swing
(``min_progress``) the foot's estimated height is within ``height_margin`` of its foothold.
From then until the leg leaves swing its reference is held where it landed, ``press_depth``
below the foothold height at rest, so the swing controller presses it lightly onto the floor.

Pure numpy, no rclpy. The swing node applies it to the plan's references before
:meth:`solo_swing.controller.SwingController.step`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from solo_msgs_py.robot import LEGS


@dataclass(frozen=True)
class TouchdownConfig:
    """``min_progress``: swing progress (0..1) from which a landing counts as early touchdown
    (before it, a low foot is still lifting off). ``height_margin``: m above the foothold's
    height at which the foot counts as down. ``press_depth``: m below the foothold height that
    a landed foot is held at (a light push onto the floor)."""

    min_progress: float = 0.5  # swing progress from which a landing is an early touchdown
    height_margin: float = 0.004  # m above the foothold at which the foot counts as down
    press_depth: float = 0.005  # m below the foothold a landed foot is held at

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_progress <= 1.0:
            raise ValueError(f"min_progress: must be in [0, 1], got {self.min_progress}")
        for name in ("height_margin", "press_depth"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value <= 0.05):
                raise ValueError(f"{name}: must be in [0, 0.05] m, got {value}")


class SwingReferences(NamedTuple):
    """(4, 3) world foot references: position m, velocity m/s, acceleration m/s^2."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class EarlyTouchdown:
    """Per leg: latched while a swing foot that landed early waits for its planned touchdown."""

    def __init__(self, config: TouchdownConfig | None = None) -> None:
        self.config = config if config is not None else TouchdownConfig()
        self._held: list[np.ndarray | None] = [None] * len(LEGS)  # reference where it landed
        self.early_landings = 0  # early touchdowns since construction

    @property
    def landed(self) -> np.ndarray:
        """(4,) bool: legs in swing held down after an early touchdown."""
        return np.array([held is not None for held in self._held])

    def reset(self) -> None:
        """Every hold ends (a tick with no leg in swing)."""
        self._held = [None] * len(LEGS)

    def wants_feet(self, in_swing: np.ndarray, swing_progress: np.ndarray) -> bool:
        """Whether :meth:`update` needs the measured feet this tick: some leg is late in its
        swing and not held yet (the node skips the forward kinematics otherwise)."""
        min_progress = self.config.min_progress
        return any(
            swinging and progress >= min_progress and held is None
            for swinging, progress, held in zip(
                in_swing.tolist(), swing_progress.tolist(), self._held, strict=True
            )
        )

    def update(
        self,
        in_swing: np.ndarray,
        swing_progress: np.ndarray,
        foot_world: np.ndarray | None,
        foothold: np.ndarray,
        references: SwingReferences,
    ) -> SwingReferences:
        """The references to track this tick: the plan's, except for the legs held down.

        in_swing: (4,) bool. swing_progress: (4,) 0..1. foot_world: (4, 3) measured foot ball
        centres (estimated base pose and joint angles), m; may be None when
        :meth:`wants_feet` is False. foothold: (4, 3) planned landing points, m. references:
        the plan's swing references.
        """
        cfg = self.config
        position, velocity, acceleration = references
        copied = False
        for leg in range(len(LEGS)):
            if not in_swing[leg]:
                self._held[leg] = None  # touched down as planned (or never swung)
                continue
            if self._held[leg] is None:
                if swing_progress[leg] < cfg.min_progress or foot_world is None:
                    continue
                if foot_world[leg, 2] > foothold[leg, 2] + cfg.height_margin:
                    continue
                held = foot_world[leg].copy()
                held[2] = foothold[leg, 2] - cfg.press_depth
                self._held[leg] = held
                self.early_landings += 1
            if not copied:
                position, velocity = position.copy(), velocity.copy()
                acceleration = acceleration.copy()
                copied = True
            position[leg] = self._held[leg]
            velocity[leg] = 0.0
            acceleration[leg] = 0.0
        return SwingReferences(position, velocity, acceleration)
