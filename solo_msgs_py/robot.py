"""The Solo-12 robot as every package sees it: joint and leg order, model files, reference poses.

This is the one place that knows where ``example-robot-data`` installs the Solo-12 description
and in which order joints and legs appear. Everything else imports these names.

Conventions (see ``CONTRACT.md``):

- joint order ``FL_HAA FL_HFE FL_KFE FR_HAA ... HR_KFE`` in every array, topic and bag;
- leg order ``FL FR HL HR``;
- frames: ``world`` fixed, z up; ``base_link`` x forward, y left, z up; SI units.
- pinocchio configuration ``q = [x y z qx qy qz qw, 12 joints]`` (nq 19, nv 18);
  MuJoCo ``qpos = [x y z qw qx qy qz, 12 joints]``.
"""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path

import numpy as np

LEGS: tuple[str, ...] = ("FL", "FR", "HL", "HR")
JOINTS_PER_LEG = 3
JOINT_SUFFIXES: tuple[str, ...] = ("HAA", "HFE", "KFE")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in JOINT_SUFFIXES)
FOOT_NAMES: tuple[str, ...] = tuple(f"{leg}_FOOT" for leg in LEGS)
N_JOINTS = len(JOINT_NAMES)  # 12

# Real actuator limits (robot_properties_solo / odri_control_interface); the URDF has
# placeholders (see SOLO12_FACTS.md).
TORQUE_LIMIT_NM = 2.7  # Nm, 12 A through gear 9 and kt 0.025 Nm/A
JOINT_VELOCITY_LIMIT = 80.0  # rad/s
JOINT_POSITION_LIMITS = {  # rad, symmetric (lower = -upper)
    "HAA": 0.9,
    "HFE": 1.45,
    "KFE": 2.8,
}
ROTOR_ARMATURE = 3.645e-4  # kg m^2, rotor inertia 4.5e-6 reflected through gear 9
FOOT_RADIUS = 0.016  # m, radius of the foot ball
GRAVITY = 9.81  # m/s^2

# Standing pose: each foot under its hip (SOLO12_FACTS): front legs [0, 0.8, -1.6],
# hind legs [0, -0.8, 1.6]; base height 0.2389 m with the feet on the floor.
STANDING_JOINT_POSITIONS = np.array(
    [0.0, 0.8, -1.6, 0.0, 0.8, -1.6, 0.0, -0.8, 1.6, 0.0, -0.8, 1.6]
)  # rad, joint order
STANDING_BASE_HEIGHT = 0.2389  # m, base origin above the floor in the standing pose

_DESCRIPTION_SUBDIR = Path("share/example-robot-data/robots/solo_description")


@functools.cache
def description_dir() -> Path:
    """Folder of the installed Solo description (``robots/``, ``srdf/``, ``meshes/``).

    Found through the ``example-robot-data`` distribution's file list, so no absolute path is
    ever committed. Raises ``FileNotFoundError`` with the reason when the package is missing.
    """
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError as exc:
        raise FileNotFoundError(
            "example-robot-data is not installed; run scripts/setup.sh"
        ) from exc
    for f in files:
        if str(f).endswith("solo_description/robots/solo12.urdf"):
            return Path(f.locate()).resolve().parent.parent
    raise FileNotFoundError("example-robot-data has no solo_description/robots/solo12.urdf")


def urdf_path() -> Path:
    """The Solo-12 URDF of example-robot-data."""
    return description_dir() / "robots" / "solo12.urdf"


def srdf_path() -> Path:
    """The Solo SRDF (reference poses ``standing``, ``straight_standing``)."""
    return description_dir() / "srdf" / "solo.srdf"


def mesh_package_root() -> Path:
    """Folder that ``package://`` URIs of the URDF are relative to (``.../share``)."""
    return description_dir().parent.parent.parent


@functools.cache
def load_pinocchio_model(with_armature: bool = True):
    """The floating-base pinocchio model of Solo-12 (nq 19, nv 18), cached.

    ``with_armature`` sets ``model.armature[6:]`` to the reflected rotor inertia, so that
    the mass matrix matches the MuJoCo model (whose joints carry the same armature).
    Callers must not mutate the returned model; use ``model.copy()`` if needed.
    """
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer())
    if with_armature:
        model.armature[6:] = ROTOR_ARMATURE
    return model


def standing_configuration() -> np.ndarray:
    """pinocchio q (19,) of the standing pose with the feet on the floor at z = 0."""
    q = np.zeros(19)
    q[2] = STANDING_BASE_HEIGHT
    q[6] = 1.0  # qw
    q[7:] = STANDING_JOINT_POSITIONS
    return q


def leg_slice(leg: str | int) -> slice:
    """Slice of a leg's three joints in a 12-vector, by name (``"FL"``) or index."""
    i = LEGS.index(leg) if isinstance(leg, str) else int(leg)
    return slice(JOINTS_PER_LEG * i, JOINTS_PER_LEG * (i + 1))


def joint_position_bounds() -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) (12,) real joint limits in rad, joint order."""
    upper = np.array([JOINT_POSITION_LIMITS[n.split("_")[1]] for n in JOINT_NAMES])
    return -upper, upper
