"""The Solo-12 MuJoCo model (MJCF), written at run time from the example-robot-data URDF.

MuJoCo cannot load the URDF as it is (``package://`` URIs, fixed base, no actuators, and the
convex hulls of the body meshes collide with each other; see ``SOLO12_FACTS.md``). This module
reads the URDF with ``xml.etree`` and writes an MJCF that keeps the URDF's kinematics and
inertias exactly (so MuJoCo's mass matrix equals pinocchio's CRBA) and adds what a simulation
needs:

- a free joint on ``base_link``;
- hinge joints ``FL_HAA .. HR_KFE`` with the rotor armature and the real joint limits;
- collision only between the floor and the foot balls (radius 0.016 m, centred on the foot
  frames, which carry sites ``FL_FOOT ..``) plus thin lower-leg capsules; the robot never
  collides with itself;
- the URDF's STL meshes as visual-only geoms (group 1);
- 12 torque motors named like the joints, each with its own ``ctrlrange`` (defaults in a
  ``childclass`` are silently not applied to actuators);
- an ``imu`` site at the base origin with ``imu_quat``, ``imu_gyro`` and ``imu_accel`` sensors;
- a light and a tracking camera ``track`` for offscreen rendering.

No absolute path is committed: the URDF and mesh folders come from ``solo_msgs_py.robot``.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from solo_msgs_py.robot import (
    FOOT_NAMES,
    FOOT_RADIUS,
    GRAVITY,
    JOINT_NAMES,
    JOINT_POSITION_LIMITS,
    LEGS,
    ROTOR_ARMATURE,
    TORQUE_LIMIT_NM,
    mesh_package_root,
    urdf_path,
)

BASE_BODY = "base_link"
FLOOR_GEOM = "floor"
IMU_SITE = "imu"
TRACKING_CAMERA = "track"
SENSOR_IMU_QUAT = "imu_quat"
SENSOR_IMU_GYRO = "imu_gyro"
SENSOR_IMU_ACCEL = "imu_accel"
PACKAGE_PREFIX = "package://"


def foot_geom_name(leg: str) -> str:
    """Name of the collision sphere of a leg's foot (``"FL"`` -> ``"FL_foot"``)."""
    return f"{leg}_foot"


def lower_leg_geom_name(leg: str) -> str:
    """Name of the collision capsule of a leg's lower leg."""
    return f"{leg}_lower_leg"


# Contact filtering. MuJoCo makes a contact between geoms a and b when
# (contype_a & conaffinity_b) or (contype_b & conaffinity_a). The floor answers to the robot
# bit and the robot geoms answer to nothing, so robot-robot pairs never collide.
FLOOR_CONTYPE = 1
FLOOR_CONAFFINITY = 2
ROBOT_CONTYPE = 2
ROBOT_CONAFFINITY = 0

CONTACT_SOLREF = (0.005, 1.0)  # (s, -) time constant and damping ratio: stiff floor, ~0.4 mm sink
TORSIONAL_FRICTION = 0.005  # m, MuJoCo's default torsional friction coefficient
ROLLING_FRICTION = 0.0001  # m, MuJoCo's default rolling friction coefficient
IMPRATIO = 100.0  # -, friction-to-normal impedance ratio: PD-held feet do not creep
LOWER_LEG_CAPSULE_RADIUS = 0.008  # m
LOWER_LEG_CAPSULE_SPAN = (0.2, 0.8)  # -, capsule ends as fractions of the knee->foot segment

VISUAL_GROUP = 1  # meshes, shown by default
COLLISION_GROUP = 3  # foot balls and capsules, hidden by default
VISUAL_RGBA = (0.8, 0.8, 0.8, 1.0)
COLLISION_RGBA = (0.9, 0.3, 0.2, 1.0)
FLOOR_HALF_THICKNESS = 0.05  # m, only used for rendering of the infinite plane
CAMERA_OFFSET = (0.9, -0.9, 0.45)  # m, camera position relative to the base, world axes
LIGHT_POS = (0.0, 0.0, 3.0)  # m, relative to the base, world axes
OFFSCREEN_SIZE = (1280, 720)  # px, largest offscreen frame


@dataclass(frozen=True)
class SimConfig:
    """Physics and sensor parameters of the Solo-12 simulation.

    Noise standard deviations apply to the measured channels only (joint encoders and IMU),
    never to the ground truth. ``accel_tick_mean``: the accelerometer reads the mean specific
    force over the physics steps since the last reading (a delta-velocity IMU output) instead
    of the instantaneous value at the reading.
    """

    physics_dt: float = 0.001  # s, MuJoCo timestep
    friction: float = 1.0  # -, sliding friction coefficient of feet and floor
    joint_damping: float = 0.0  # Nm s/rad, viscous damping on every leg joint
    joint_position_noise: float = 0.0  # rad, std dev of encoder noise
    joint_velocity_noise: float = 0.0  # rad/s, std dev of joint velocity noise
    gyro_noise: float = 0.0  # rad/s, std dev of gyro noise
    accel_noise: float = 0.0  # m/s^2, std dev of accelerometer noise
    orientation_noise: float = 0.0  # rad, std dev of each axis of the orientation error
    seed: int = 0  # -, seed of the sensor-noise generator
    accel_tick_mean: bool = True

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "accel_tick_mean":
                if not isinstance(value, bool):
                    raise ValueError(f"accel_tick_mean must be a bool, got {value!r}")
                continue
            if f.name == "seed":
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise ValueError(f"seed must be an int, got {value!r}")
                if value < 0:
                    raise ValueError(f"seed must be >= 0, got {value}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ValueError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value}")
            if f.name in ("physics_dt", "friction"):
                if value <= 0.0:
                    raise ValueError(f"{f.name} must be > 0, got {value}")
            elif value < 0.0:
                raise ValueError(f"{f.name} must be >= 0, got {value}")


@dataclass(frozen=True)
class _UrdfJoint:
    name: str
    kind: str  # "revolute", "continuous" or "fixed"
    parent: str
    child: str
    xyz: np.ndarray  # (3,) m, child frame origin in the parent frame
    rpy: np.ndarray  # (3,) rad, child frame orientation in the parent frame
    axis: np.ndarray  # (3,) -, unit axis in the child frame


def _floats(text: str | None, default: str) -> np.ndarray:
    return np.array([float(v) for v in (text or default).split()])


def _fmt(values) -> str:
    """Full-precision text for MJCF attributes (repr round-trips every float)."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def _rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _rpy_to_quat_wxyz(rpy: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of URDF roll-pitch-yaw (same rotation as _rpy_to_matrix)."""
    hr, hp, hy = 0.5 * rpy[0], 0.5 * rpy[1], 0.5 * rpy[2]
    cr, sr = math.cos(hr), math.sin(hr)
    cp, sp = math.cos(hp), math.sin(hp)
    cy, sy = math.cos(hy), math.sin(hy)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def _set_pose(element: ET.Element, xyz: np.ndarray, rpy: np.ndarray) -> None:
    element.set("pos", _fmt(xyz))
    if np.any(rpy != 0.0):
        element.set("quat", _fmt(_rpy_to_quat_wxyz(rpy)))


def _origin(element: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    origin = element.find("origin")
    if origin is None:
        return np.zeros(3), np.zeros(3)
    return _floats(origin.get("xyz"), "0 0 0"), _floats(origin.get("rpy"), "0 0 0")


def _mesh_file(uri: str) -> Path:
    """Absolute path of a URDF mesh URI (``package://...`` or a plain path)."""
    if uri.startswith(PACKAGE_PREFIX):
        path = mesh_package_root() / uri[len(PACKAGE_PREFIX) :]
    else:
        path = Path(uri)
    if not path.is_file():
        raise FileNotFoundError(f"URDF mesh {uri!r} not found at {path}")
    return path


def _camera_xyaxes(offset: tuple[float, float, float]) -> np.ndarray:
    """xyaxes (6,) of a camera at ``offset`` from its target, looking at it, image upright."""
    z = np.asarray(offset, dtype=float)
    z /= np.linalg.norm(z)  # MuJoCo cameras look along their -z axis
    x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.concatenate([x, y])


class _MjcfWriter:
    """Walks the URDF tree from ``base_link`` and writes the MJCF elements."""

    def __init__(self, urdf_root: ET.Element, config: SimConfig) -> None:
        self.config = config
        self.links = {link.get("name"): link for link in urdf_root.findall("link")}
        self.children: dict[str, list[_UrdfJoint]] = {}
        for j in urdf_root.findall("joint"):
            xyz, rpy = _origin(j)
            axis_el = j.find("axis")
            axis = _floats(axis_el.get("xyz") if axis_el is not None else None, "1 0 0")
            joint = _UrdfJoint(
                name=j.get("name"),
                kind=j.get("type"),
                parent=j.find("parent").get("link"),
                child=j.find("child").get("link"),
                xyz=xyz,
                rpy=rpy,
                axis=axis / np.linalg.norm(axis),
            )
            self.children.setdefault(joint.parent, []).append(joint)
        self.meshes: dict[Path, str] = {}  # mesh file -> MJCF asset name
        self.friction = _fmt([config.friction, TORSIONAL_FRICTION, ROLLING_FRICTION])
        self.solref = _fmt(CONTACT_SOLREF)

    def mesh_asset(self, uri: str) -> str:
        path = _mesh_file(uri)
        if path not in self.meshes:
            self.meshes[path] = f"mesh_{len(self.meshes)}_{path.stem}"
        return self.meshes[path]

    def add_inertial(self, body: ET.Element, link: ET.Element) -> None:
        inertial = link.find("inertial")
        if inertial is None:
            raise ValueError(f"URDF link {link.get('name')!r} has no inertial")
        xyz, rpy = _origin(inertial)
        i = inertial.find("inertia")
        ixx, iyy, izz, ixy, ixz, iyz = (
            float(i.get(k, "0")) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
        )
        tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        rot = _rpy_to_matrix(rpy)
        tensor = rot @ tensor @ rot.T  # expressed in the body frame, about the COM
        ET.SubElement(
            body,
            "inertial",
            pos=_fmt(xyz),
            mass=_fmt(float(inertial.find("mass").get("value"))),
            fullinertia=_fmt(
                [
                    tensor[0, 0],
                    tensor[1, 1],
                    tensor[2, 2],
                    tensor[0, 1],
                    tensor[0, 2],
                    tensor[1, 2],
                ]
            ),
        )

    def add_visuals(self, body: ET.Element, link: ET.Element) -> None:
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue  # the Solo URDF only has meshes; primitives would need their own code
            geom = ET.SubElement(
                body,
                "geom",
                type="mesh",
                mesh=self.mesh_asset(mesh.get("filename")),
                contype="0",
                conaffinity="0",
                group=str(VISUAL_GROUP),
                rgba=_fmt(VISUAL_RGBA),
            )
            _set_pose(geom, *_origin(visual))

    def add_collision(self, body: ET.Element, link_name: str, joint: _UrdfJoint | None) -> None:
        common = {
            "contype": str(ROBOT_CONTYPE),
            "conaffinity": str(ROBOT_CONAFFINITY),
            "group": str(COLLISION_GROUP),
            "rgba": _fmt(COLLISION_RGBA),
            "friction": self.friction,
            "solref": self.solref,
        }
        if link_name in FOOT_NAMES:
            leg = link_name.split("_")[0]
            ET.SubElement(
                body,
                "geom",
                name=foot_geom_name(leg),
                type="sphere",
                size=_fmt(FOOT_RADIUS),
                pos="0 0 0",
                **common,
            )
            ET.SubElement(body, "site", name=link_name, pos="0 0 0", size=_fmt(FOOT_RADIUS))
        for leg in LEGS:
            if link_name != f"{leg}_LOWER_LEG":
                continue
            feet = [j for j in self.children.get(link_name, []) if j.child == f"{leg}_FOOT"]
            if len(feet) != 1:
                raise ValueError(f"URDF link {link_name!r} has no child {leg}_FOOT")
            start, end = (s * feet[0].xyz for s in LOWER_LEG_CAPSULE_SPAN)
            ET.SubElement(
                body,
                "geom",
                name=lower_leg_geom_name(leg),
                type="capsule",
                size=_fmt(LOWER_LEG_CAPSULE_RADIUS),
                fromto=_fmt(np.concatenate([start, end])),
                **common,
            )

    def add_joint(self, body: ET.Element, joint: _UrdfJoint) -> None:
        if joint.kind == "fixed":
            return  # a body without a joint is welded to its parent
        if joint.kind not in ("revolute", "continuous"):
            raise ValueError(f"URDF joint {joint.name!r} has unsupported type {joint.kind!r}")
        if joint.name not in JOINT_NAMES:
            raise ValueError(f"URDF joint {joint.name!r} is not one of {JOINT_NAMES}")
        limit = JOINT_POSITION_LIMITS[joint.name.split("_")[1]]
        ET.SubElement(
            body,
            "joint",
            name=joint.name,
            type="hinge",
            pos="0 0 0",
            axis=_fmt(joint.axis),
            range=_fmt([-limit, limit]),
            limited="true",
            armature=_fmt(ROTOR_ARMATURE),
            damping=_fmt(self.config.joint_damping),
        )

    def add_body(self, parent: ET.Element, link_name: str, joint: _UrdfJoint | None) -> None:
        link = self.links[link_name]
        body = ET.SubElement(parent, "body", name=link_name)
        if joint is None:
            # The floating base: placed by reset(), a free joint and the IMU at its origin.
            body.set("pos", "0 0 0")
            ET.SubElement(body, "freejoint", name=BASE_BODY)
            ET.SubElement(body, "site", name=IMU_SITE, pos="0 0 0", size="0.01")
            ET.SubElement(
                body,
                "camera",
                name=TRACKING_CAMERA,
                mode="trackcom",
                pos=_fmt(CAMERA_OFFSET),
                xyaxes=_fmt(_camera_xyaxes(CAMERA_OFFSET)),
            )
            ET.SubElement(
                body,
                "light",
                name="top",
                mode="trackcom",
                pos=_fmt(LIGHT_POS),
                dir="0 0 -1",
                directional="false",
                castshadow="true",
            )
        else:
            _set_pose(body, joint.xyz, joint.rpy)
            self.add_joint(body, joint)
        self.add_inertial(body, link)
        self.add_visuals(body, link)
        self.add_collision(body, link_name, joint)
        for child in self.children.get(link_name, []):
            self.add_body(body, child.child, child)


def build_mjcf(config: SimConfig | None = None) -> str:
    """MJCF XML text of the Solo-12 scene (robot, floor, light, camera), built from the URDF.

    ``config`` sets the timestep, foot/floor friction and joint damping (defaults: SimConfig()).
    Mesh paths are absolute paths computed at run time from the installed example-robot-data.
    """
    config = SimConfig() if config is None else config
    if not isinstance(config, SimConfig):
        raise ValueError(f"config must be a SimConfig, got {type(config).__name__}")
    writer = _MjcfWriter(ET.parse(urdf_path()).getroot(), config)

    mujoco_el = ET.Element("mujoco", model="solo12")
    ET.SubElement(mujoco_el, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(
        mujoco_el,
        "option",
        timestep=_fmt(config.physics_dt),
        gravity=_fmt([0.0, 0.0, -GRAVITY]),
        cone="elliptic",
        impratio=_fmt(IMPRATIO),
    )
    visual = ET.SubElement(mujoco_el, "visual")
    ET.SubElement(
        visual, "global", offwidth=str(OFFSCREEN_SIZE[0]), offheight=str(OFFSCREEN_SIZE[1])
    )
    asset = ET.SubElement(mujoco_el, "asset")
    ET.SubElement(
        asset,
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        width="512",
        height="512",
        rgb1="0.25 0.3 0.35",
        rgb2="0.35 0.4 0.45",
    )
    ET.SubElement(
        asset, "material", name="grid", texture="grid", texrepeat="4 4", texuniform="true"
    )
    worldbody = ET.SubElement(mujoco_el, "worldbody")
    ET.SubElement(
        worldbody,
        "geom",
        name=FLOOR_GEOM,
        type="plane",
        size=_fmt([0.0, 0.0, FLOOR_HALF_THICKNESS]),
        material="grid",
        contype=str(FLOOR_CONTYPE),
        conaffinity=str(FLOOR_CONAFFINITY),
        friction=writer.friction,
        solref=writer.solref,
    )
    writer.add_body(worldbody, BASE_BODY, None)

    # Mesh assets are known only after the walk; insert them into <asset>.
    for path, name in writer.meshes.items():
        ET.SubElement(asset, "mesh", name=name, file=str(path))

    actuator = ET.SubElement(mujoco_el, "actuator")
    for name in JOINT_NAMES:
        ET.SubElement(
            actuator,
            "motor",
            name=name,
            joint=name,
            gear="1",
            ctrlrange=_fmt([-TORQUE_LIMIT_NM, TORQUE_LIMIT_NM]),
            ctrllimited="true",
        )
    sensor = ET.SubElement(mujoco_el, "sensor")
    ET.SubElement(sensor, "framequat", name=SENSOR_IMU_QUAT, objtype="site", objname=IMU_SITE)
    ET.SubElement(sensor, "gyro", name=SENSOR_IMU_GYRO, site=IMU_SITE)
    ET.SubElement(sensor, "accelerometer", name=SENSOR_IMU_ACCEL, site=IMU_SITE)

    ET.indent(mujoco_el)
    return ET.tostring(mujoco_el, encoding="unicode")
