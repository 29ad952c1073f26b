"""The generated MJCF: names, limits, actuators, contact filtering, config validation."""

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from solo_msgs_py.robot import (
    FOOT_NAMES,
    JOINT_NAMES,
    JOINT_POSITION_LIMITS,
    LEGS,
    ROTOR_ARMATURE,
    TORQUE_LIMIT_NM,
)
from solo_sim_bridge.mjcf import (
    FLOOR_GEOM,
    IMU_SITE,
    SENSOR_IMU_ACCEL,
    SENSOR_IMU_GYRO,
    SENSOR_IMU_QUAT,
    TRACKING_CAMERA,
    SimConfig,
    build_mjcf,
    foot_geom_name,
    lower_leg_geom_name,
)

TOTAL_MASS = 2.50000279  # kg, SOLO12_FACTS


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(build_mjcf())


def _id(model, obj, name):
    i = mujoco.mj_name2id(model, obj, name)
    assert i >= 0, name
    return i


def test_sizes_and_total_mass(model):
    assert (model.nq, model.nv, model.nu) == (19, 18, 12)
    np.testing.assert_allclose(np.sum(model.body_mass), TOTAL_MASS, atol=1e-8)


@pytest.mark.parametrize("name", JOINT_NAMES)
def test_joint_limits_armature_and_motor(model, name):
    j = _id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    limit = JOINT_POSITION_LIMITS[name.split("_")[1]]
    assert model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    assert model.jnt_limited[j]
    np.testing.assert_allclose(model.jnt_range[j], [-limit, limit])
    np.testing.assert_allclose(model.dof_armature[model.jnt_dofadr[j]], ROTOR_ARMATURE)
    a = _id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
    assert model.actuator_trnid[a, 0] == j
    assert model.actuator_ctrllimited[a]
    np.testing.assert_allclose(model.actuator_ctrlrange[a], [-TORQUE_LIMIT_NM, TORQUE_LIMIT_NM])
    np.testing.assert_allclose(model.actuator_gear[a, 0], 1.0)


def test_named_sites_sensors_camera(model):
    for name in (*FOOT_NAMES, IMU_SITE):
        _id(model, mujoco.mjtObj.mjOBJ_SITE, name)
    dims = {SENSOR_IMU_QUAT: 4, SENSOR_IMU_GYRO: 3, SENSOR_IMU_ACCEL: 3}
    for name, dim in dims.items():
        assert model.sensor_dim[_id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)] == dim
    _id(model, mujoco.mjtObj.mjOBJ_CAMERA, TRACKING_CAMERA)
    assert model.nlight >= 1


def _collides(model, g1, g2) -> bool:
    return bool(
        (model.geom_contype[g1] & model.geom_conaffinity[g2])
        or (model.geom_contype[g2] & model.geom_conaffinity[g1])
    )


def test_only_feet_and_shanks_touch_only_the_floor(model):
    floor = _id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
    colliders = {
        _id(model, mujoco.mjtObj.mjOBJ_GEOM, f(leg))
        for leg in LEGS
        for f in (foot_geom_name, lower_leg_geom_name)
    }
    robot = [g for g in range(model.ngeom) if g != floor]
    for g in robot:
        assert _collides(model, g, floor) == (g in colliders), g
        for h in robot:
            assert not _collides(model, g, h), (g, h)


def test_meshes_are_visual_only(model):
    meshes = np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH)
    assert meshes.size == 17  # base + 4 x (shoulder, upper leg, lower leg, foot)
    assert np.all(model.geom_contype[meshes] == 0)
    assert np.all(model.geom_conaffinity[meshes] == 0)
    assert np.all(model.geom_group[meshes] == 1)


def test_foot_balls_contact_parameters(model):
    for leg in LEGS:
        g = _id(model, mujoco.mjtObj.mjOBJ_GEOM, foot_geom_name(leg))
        np.testing.assert_allclose(model.geom_size[g, 0], 0.016)
        np.testing.assert_allclose(model.geom_solref[g], [0.005, 1.0])
        site = _id(model, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_FOOT")
        assert model.site_bodyid[site] == model.geom_bodyid[g]
        np.testing.assert_allclose(model.site_pos[site], model.geom_pos[g])


def test_options_and_friction():
    model = mujoco.MjModel.from_xml_string(build_mjcf(SimConfig(friction=0.4, physics_dt=0.002)))
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    np.testing.assert_allclose(model.opt.impratio, 100.0)
    np.testing.assert_allclose(model.opt.timestep, 0.002)
    for name in (FLOOR_GEOM, foot_geom_name("FL")):
        g = _id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        np.testing.assert_allclose(model.geom_friction[g, 0], 0.4)


def test_joint_damping_applied():
    model = mujoco.MjModel.from_xml_string(build_mjcf(SimConfig(joint_damping=0.05)))
    j = _id(model, mujoco.mjtObj.mjOBJ_JOINT, "HR_KFE")
    np.testing.assert_allclose(model.dof_damping[model.jnt_dofadr[j]], 0.05)


def test_mesh_files_exist_and_no_package_uri():
    root = ET.fromstring(build_mjcf())
    files = [m.get("file") for m in root.iter("mesh")]
    assert files and all(Path(f).is_file() for f in files)
    assert "package://" not in build_mjcf()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("physics_dt", 0.0),
        ("physics_dt", float("nan")),
        ("friction", -1.0),
        ("joint_damping", -0.1),
        ("gyro_noise", float("inf")),
        ("accel_noise", -1e-3),
        ("joint_position_noise", "0.1"),
        ("seed", -1),
        ("seed", 1.5),
        ("accel_tick_mean", 1),
        ("accel_tick_mean", "yes"),
    ],
)
def test_config_validation_names_field(field, value):
    with pytest.raises(ValueError, match=field):
        replace(SimConfig(), **{field: value})


def test_build_mjcf_rejects_wrong_config_type():
    with pytest.raises(ValueError, match="config"):
        build_mjcf({"friction": 1.0})
