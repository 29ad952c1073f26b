"""Leg kinematics of Solo-12 relative to the base, for the estimator (private module).

The foot position relative to the base, expressed in ``base_link``, depends only on the leg
joints, so it is evaluated on the floating-base pinocchio model with the base at the identity
pose and at rest ("fixed-base evaluation"). Foot frames ``FL_FOOT ..`` are the foot ball
centres, ``FOOT_RADIUS`` above the ground contact point.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from solo_msgs_py.robot import FOOT_NAMES, load_pinocchio_model

N_FEET = len(FOOT_NAMES)  # 4
_BASE_DOF_Q = 7  # pinocchio free-flyer configuration size [x y z qx qy qz qw]
_BASE_DOF_V = 6  # pinocchio free-flyer velocity size


class FootKinematics(NamedTuple):
    """Foot ball centres relative to the base origin, in ``base_link``.

    ``positions``: (4, 3) m; ``velocities``: (4, 3) m/s, the time derivative of ``positions``
    as seen from the base (joint motion only, no base rotation term); ``angular_velocities``:
    (4, 3) rad/s, angular velocity of each lower leg (foot ball) relative to the base, in
    base_link. Leg order FL FR HL HR.
    """

    positions: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray


class LegKinematics:
    """Foot positions and velocities relative to the base from joint q, q̇ (pinocchio)."""

    def __init__(self) -> None:
        self._model = load_pinocchio_model()
        self._data = self._model.createData()
        self._frame_ids = [self._model.getFrameId(name) for name in FOOT_NAMES]
        self._q = pin.neutral(self._model)  # base at the identity pose
        self._v = np.zeros(self._model.nv)  # base at rest

    def feet(self, q: np.ndarray, dq: np.ndarray) -> FootKinematics:
        """Foot kinematics for joint positions ``q`` (12,) rad and velocities ``dq`` (12,) rad/s.

        The caller validates shape and finiteness; this is an inner-loop function.
        """
        model, data = self._model, self._data
        self._q[_BASE_DOF_Q:] = q
        self._v[_BASE_DOF_V:] = dq
        pin.forwardKinematics(model, data, self._q, self._v)
        # With the base at identity, world == base_link, so these are r_i in base_link. One
        # array per quantity from the per-foot results (row-by-row writes cost more per tick).
        positions = np.array(
            [pin.updateFramePlacement(model, data, fid).translation for fid in self._frame_ids]
        )
        twists = np.array(  # (4, 6): linear, angular
            [
                pin.getFrameVelocity(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
                for fid in self._frame_ids
            ]
        )
        return FootKinematics(positions, twists[:, :3], twists[:, 3:])
