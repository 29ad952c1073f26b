"""Shared fixtures: pinocchio reference models of Solo-12."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solo_msgs_py.robot import ROTOR_ARMATURE, load_pinocchio_model, urdf_path


@pytest.fixture(scope="session")
def pin_model():
    """Floating-base pinocchio model with armature (nq 19, nv 18)."""
    return load_pinocchio_model()


@pytest.fixture(scope="session")
def pin_data(pin_model):
    return pin_model.createData()


def _floating_q(q12: np.ndarray) -> np.ndarray:
    q = np.zeros(19)
    q[6] = 1.0
    q[7:] = q12
    return q


@pytest.fixture(scope="session")
def floating_q():
    """Function q12 -> pinocchio q (19,) with the base at the identity pose."""
    return _floating_q


@pytest.fixture(scope="session")
def fixed_leg_models():
    """Per leg: a fixed-base pinocchio model with only that leg's 3 joints (armature set)."""
    full = pin.buildModelFromUrdf(str(urdf_path()))
    models = []
    for leg in range(4):
        lock = [
            full.getJointId(full.names[j]) for j in range(1, full.njoints) if (j - 1) // 3 != leg
        ]
        reduced = pin.buildReducedModel(full, lock, np.zeros(full.nq))
        reduced.armature[:] = ROTOR_ARMATURE
        models.append(reduced)
    return models
