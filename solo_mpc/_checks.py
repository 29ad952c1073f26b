"""Input checks shared by the command-mux stages (:mod:`solo_mpc.knee_guard`,
:mod:`solo_mpc.speed_governor`)."""

from __future__ import annotations

import numpy as np

from solo_msgs_py.convert import as_vector
from solo_msgs_py.robot import N_JOINTS


def joint_torques_and(
    torques: object, joint_values: object, name: str
) -> tuple[np.ndarray, np.ndarray]:
    """``torques`` and ``joint_values`` as finite (12,) float64 arrays, checked by
    :func:`solo_msgs_py.convert.as_vector`; a ValueError naming both (``name`` is the
    second's) and which one is wrong otherwise."""
    try:
        return as_vector(torques, N_JOINTS, "torques"), as_vector(joint_values, N_JOINTS, name)
    except ValueError as exc:
        raise ValueError(f"torques and {name}: {exc}") from exc
