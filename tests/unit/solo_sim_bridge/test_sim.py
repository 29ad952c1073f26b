"""SoloSim against pinocchio (mass matrix, gravity, feet), standing, sensors, pushes, errors."""

import time

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from solo_msgs_py.robot import (
    FOOT_NAMES,
    FOOT_RADIUS,
    GRAVITY,
    N_JOINTS,
    STANDING_BASE_HEIGHT,
    STANDING_JOINT_POSITIONS,
    TORQUE_LIMIT_NM,
    joint_position_bounds,
    load_pinocchio_model,
)
from solo_sim_bridge.mjcf import SENSOR_IMU_ACCEL
from solo_sim_bridge.sim import SimConfig, SoloSim

KP = 3.0  # Nm/rad, standing PD of the smoke test
KD = 0.2  # Nm s/rad
N_RANDOM = 5  # random configurations per dynamics comparison
DYNAMICS_TOL = 1e-9


@pytest.fixture(scope="module")
def sim() -> SoloSim:
    return SoloSim()


@pytest.fixture(scope="module")
def pin_model():
    return load_pinocchio_model()


def _random_q(rng: np.random.Generator) -> np.ndarray:
    lower, upper = joint_position_bounds()
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    return np.concatenate([rng.uniform(-1.0, 1.0, 3), quat, rng.uniform(lower, upper)])


def _velocity_map(sim: SoloSim) -> np.ndarray:
    """(18, 18) T with v_mujoco[idx] = T v_pinocchio (base linear velocity world vs body)."""
    rot = sim.data.xmat[mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, "base_link")]
    t = np.eye(18)
    t[:3, :3] = rot.reshape(3, 3)
    return t


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_mass_matrix_matches_crba(sim, pin_model, seed):
    q = _random_q(np.random.default_rng(seed))
    sim.set_pinocchio_state(q)
    m_full = np.zeros((sim.model.nv, sim.model.nv))
    mujoco.mj_fullM(sim.model, sim.data, m_full)
    idx = sim.mujoco_velocity_indices()
    t = _velocity_map(sim)
    m_mujoco_in_pin = t.T @ m_full[np.ix_(idx, idx)] @ t

    data = pin_model.createData()
    m_pin = pin.crba(pin_model, data, q)
    m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
    np.testing.assert_allclose(m_mujoco_in_pin, m_pin, atol=DYNAMICS_TOL, rtol=0)
    np.testing.assert_allclose(m_pin[0, 0], 2.50000279, atol=1e-8)  # total mass


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_gravity_matches_pinocchio(sim, pin_model, seed):
    q = _random_q(np.random.default_rng(100 + seed))
    sim.set_pinocchio_state(q)  # zero velocity: qfrc_bias is the gravity term only
    idx = sim.mujoco_velocity_indices()
    g_mujoco_in_pin = _velocity_map(sim).T @ sim.data.qfrc_bias[idx]
    g_pin = pin.computeGeneralizedGravity(pin_model, pin_model.createData(), q)
    np.testing.assert_allclose(g_mujoco_in_pin, g_pin, atol=DYNAMICS_TOL, rtol=0)


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_bias_with_velocity_matches_rnea(sim, pin_model, seed):
    rng = np.random.default_rng(200 + seed)
    q, v = _random_q(rng), rng.normal(size=18)
    sim.set_pinocchio_state(q, v)
    np.testing.assert_allclose(sim.pinocchio_configuration(), q, atol=1e-12)
    np.testing.assert_allclose(sim.pinocchio_velocity(), v, atol=1e-12)
    idx = sim.mujoco_velocity_indices()
    t = _velocity_map(sim)
    np.testing.assert_allclose(sim.data.qvel[idx], t @ v, atol=1e-12)
    # v_mj = T(q) v_pin, so v_mj' = T v_pin' + T' v_pin and the bias terms differ by
    # M_mj T' v_pin, where T' v_pin = R (w x v_local) in the base linear rows.
    m_full = np.zeros((sim.model.nv, sim.model.nv))
    mujoco.mj_fullM(sim.model, sim.data, m_full)
    t_dot_v = np.zeros(18)
    t_dot_v[:3] = t[:3, :3] @ np.cross(v[3:6], v[:3])
    b_mujoco_in_pin = t.T @ (sim.data.qfrc_bias[idx] + m_full[np.ix_(idx, idx)] @ t_dot_v)
    b_pin = pin.rnea(pin_model, pin_model.createData(), q, v, np.zeros(18))
    np.testing.assert_allclose(b_mujoco_in_pin, b_pin, atol=DYNAMICS_TOL, rtol=0)


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_foot_sites_match_pinocchio_frames(sim, pin_model, seed):
    q = _random_q(np.random.default_rng(300 + seed))
    sim.set_pinocchio_state(q)
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, q)
    for name in FOOT_NAMES:
        site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, name)
        expected = data.oMf[pin_model.getFrameId(name)].translation
        np.testing.assert_allclose(sim.data.site_xpos[site], expected, atol=DYNAMICS_TOL, rtol=0)


def test_reset_places_feet_on_floor(sim):
    sim.reset()
    reading = sim.read()
    assert reading.time == 0.0
    np.testing.assert_allclose(reading.base_position, [0, 0, STANDING_BASE_HEIGHT], atol=1e-3)
    np.testing.assert_allclose(reading.base_quaternion_xyzw, [0, 0, 0, 1])
    feet = [mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, n) for n in FOOT_NAMES]
    np.testing.assert_allclose(sim.data.site_xpos[feet, 2], FOOT_RADIUS, atol=5e-4)
    assert np.all(reading.foot_contact_forces > 0.0)  # the feet carry the robot from t = 0
    sim.reset(base_height=0.5)
    assert sim.read().base_position[2] == 0.5
    assert np.all(sim.read().foot_contact_forces == 0.0)


def _stand(sim: SoloSim, duration: float) -> list:
    readings = []
    n = round(duration / sim.timestep)
    for _ in range(n):
        r = sim.read()
        tau = KP * (STANDING_JOINT_POSITIONS - r.joint_positions) - KD * r.joint_velocities
        sim.step(tau, 1)
        readings.append(r)
    return readings


def test_stands_under_joint_pd_with_four_contacts():
    sim = SoloSim()
    start = time.perf_counter()
    _stand(sim, 2.0)  # step() raises on any MuJoCo warning
    elapsed = time.perf_counter() - start
    r = sim.read()
    np.testing.assert_allclose(r.time, 2.0, atol=1e-9)
    assert np.all(sim.data.warning.number == 0)
    assert sim.data.ncon == 4
    # Kp 3 is soft: the legs sag ~21 mm below the rigid standing height (measured 0.2177 m).
    np.testing.assert_allclose(r.base_position[2], STANDING_BASE_HEIGHT, atol=0.025)
    np.testing.assert_allclose(r.base_position[:2], 0.0, atol=1e-3)
    np.testing.assert_allclose(np.sum(r.foot_contact_forces), 2.50000279 * GRAVITY, rtol=1e-3)
    np.testing.assert_allclose(r.foot_contact_forces, np.mean(r.foot_contact_forces), rtol=1e-3)
    np.testing.assert_allclose(r.imu_linear_acceleration, [0, 0, GRAVITY], atol=1e-3)
    np.testing.assert_allclose(r.imu_angular_velocity, 0.0, atol=1e-3)
    np.testing.assert_allclose(r.base_linear_velocity_body, 0.0, atol=1e-3)
    print(f"2 s stand with a read every step: {elapsed:.3f} s wall")


def test_mj_step_timing(capsys):
    sim = SoloSim()
    n = 2000
    start = time.perf_counter()
    mujoco.mj_step(sim.model, sim.data, n)
    per_step = (time.perf_counter() - start) / n
    with capsys.disabled():
        print(f"\nmj_step: {per_step * 1e6:.1f} us")
    assert per_step < 1e-3  # faster than real time at dt 1 ms, even on a loaded machine


def test_construction_timing(capsys):
    start = time.perf_counter()
    SoloSim()
    elapsed = time.perf_counter() - start
    with capsys.disabled():
        print(f"\nSoloSim(): {elapsed * 1e3:.1f} ms")
    assert elapsed < 5.0


def test_imu_at_rest_reads_gravity_up_in_body_frame():
    sim = SoloSim()
    _stand(sim, 0.5)
    r = sim.read()
    np.testing.assert_allclose(r.imu_linear_acceleration, [0, 0, GRAVITY], atol=5e-3)
    np.testing.assert_allclose(r.imu_quaternion_xyzw, r.base_quaternion_xyzw, atol=1e-12)


def test_free_fall_accelerometer_reads_zero(sim):
    sim.reset(base_height=1.0)
    sim.step(np.zeros(N_JOINTS), 10)
    r = sim.read()
    np.testing.assert_allclose(r.imu_linear_acceleration, 0.0, atol=1e-9)
    np.testing.assert_allclose(r.base_linear_velocity_world, [0, 0, -GRAVITY * 0.01], atol=1e-9)


def _imu_velocity_world(sim: SoloSim) -> np.ndarray:
    """World-frame linear velocity of the IMU site (MuJoCo's own, not from the sensors)."""
    site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, "imu")
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(sim.model, sim.data, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
    return vel[3:]


def _delta_v_errors(accel_tick_mean: bool, steps_per_tick: int = 4) -> np.ndarray:
    """Per tick, |R a dt + g dt - dv| m/s of the IMU site: how well one accelerometer reading
    per tick predicts the tick's velocity change, through a 6 cm drop with its impacts."""
    from scipy.spatial.transform import Rotation

    sim = SoloSim(SimConfig(accel_tick_mean=accel_tick_mean))
    sim.reset(base_height=STANDING_BASE_HEIGHT + 0.06)
    tick = steps_per_tick * sim.timestep
    sim.read()
    v_before = _imu_velocity_world(sim)
    errors = []
    for k in range(250):
        sim.step(np.full(N_JOINTS, 0.3 * np.sin(0.05 * k)), steps_per_tick)
        r = sim.read()
        v_after = _imu_velocity_world(sim)
        rot = Rotation.from_quat(r.base_quaternion_xyzw).as_matrix()
        predicted = (rot @ r.imu_linear_acceleration - [0.0, 0.0, GRAVITY]) * tick
        errors.append(np.linalg.norm(predicted - (v_after - v_before)))
        v_before = v_after
    return np.array(errors)


def test_accelerometer_mean_over_the_tick_predicts_its_velocity_change():
    # The tick mean is what a delta-velocity IMU output gives; a single sample at the tick
    # aliases a 1 ms impact over the whole 4 ms tick (left: measured 0.005 vs 0.23 m/s).
    mean, instantaneous = _delta_v_errors(True), _delta_v_errors(False)
    assert mean.max() < 0.02
    assert instantaneous.max() > 10 * mean.max()  # the control: sampling does alias
    assert mean.sum() < 0.1 * instantaneous.sum()


def test_accelerometer_mean_is_the_mean_of_the_steps_since_the_last_reading():
    tau = np.full(N_JOINTS, 0.5)
    averaged, stepwise = SoloSim(), SoloSim(SimConfig(accel_tick_mean=False))
    for s in (averaged, stepwise):
        s.reset(base_height=STANDING_BASE_HEIGHT + 0.02)
    averaged.step(tau, 2)
    averaged.step(tau, 3)  # two calls before one reading: one mean over all five steps
    sensor = mujoco.mj_name2id(stepwise.model, mujoco.mjtObj.mjOBJ_SENSOR, SENSOR_IMU_ACCEL)
    adr = stepwise.model.sensor_adr[sensor]
    samples = []
    for _ in range(5):
        stepwise.step(tau, 1)  # after a step: the values of that step's start, as integrated
        samples.append(stepwise.data.sensordata[adr : adr + 3].copy())
    np.testing.assert_allclose(
        averaged.read().imu_linear_acceleration, np.mean(samples, axis=0), atol=1e-12
    )
    # Right after a reading (or a state set by hand) there is no mean: the value now.
    np.testing.assert_allclose(
        averaged.read().imu_linear_acceleration,
        stepwise.read().imu_linear_acceleration,
        atol=1e-12,
    )


def _noisy_config(seed: int) -> SimConfig:
    return SimConfig(
        joint_position_noise=1e-3,
        joint_velocity_noise=1e-2,
        gyro_noise=1e-2,
        accel_noise=0.1,
        orientation_noise=1e-3,
        seed=seed,
    )


MEASURED = (
    "joint_positions",
    "joint_velocities",
    "imu_quaternion_xyzw",
    "imu_angular_velocity",
    "imu_linear_acceleration",
)
TRUE = (
    "joint_torques",
    "base_position",
    "base_quaternion_xyzw",
    "base_linear_velocity_world",
    "base_linear_velocity_body",
    "base_angular_velocity_body",
    "foot_contact_forces",
)


def test_noise_is_deterministic_per_seed_and_only_on_measurements():
    a, b, c = (SoloSim(_noisy_config(s)) for s in (7, 7, 8))
    clean = SoloSim()
    for s in (a, b, c, clean):
        s.step(np.zeros(N_JOINTS), 5)
    ra, rb, rc, r0 = (s.read() for s in (a, b, c, clean))
    for name in MEASURED:
        np.testing.assert_array_equal(getattr(ra, name), getattr(rb, name))
        assert not np.array_equal(getattr(ra, name), getattr(rc, name)), name
        assert not np.array_equal(getattr(ra, name), getattr(r0, name)), name
    for name in TRUE:
        np.testing.assert_array_equal(getattr(ra, name), getattr(r0, name))
    np.testing.assert_allclose(np.linalg.norm(ra.imu_quaternion_xyzw), 1.0)
    a.reset()
    a.step(np.zeros(N_JOINTS), 5)
    np.testing.assert_array_equal(a.read().joint_positions, ra.joint_positions)  # re-seeded


def test_readings_are_read_only(sim):
    sim.reset()
    r = sim.read()
    with pytest.raises(ValueError, match="read-only"):
        r.joint_positions[0] = 1.0


@pytest.mark.parametrize(
    "torques",
    [np.zeros(11), np.zeros((12, 1)), np.full(12, np.nan), np.full(12, np.inf), "bad"],
)
def test_bad_torques_raise(sim, torques):
    sim.reset()
    with pytest.raises(ValueError, match="torques"):
        sim.step(torques, 1)
    assert sim.time == 0.0


@pytest.mark.parametrize("n_steps", [0, -1, 1.5, True])
def test_bad_n_steps_raise(sim, n_steps):
    with pytest.raises(ValueError, match="n_steps"):
        sim.step(np.zeros(N_JOINTS), n_steps)


def test_torques_are_clamped_and_mapped_by_name(sim):
    sim.reset()
    command = np.linspace(-5.0, 5.0, N_JOINTS)
    sim.step(command, 1)
    applied = sim.read().joint_torques
    np.testing.assert_allclose(applied, np.clip(command, -TORQUE_LIMIT_NM, TORQUE_LIMIT_NM))
    # The torque reaches the joint with the same name (qfrc_actuator is in dof space).
    dofs = sim.mujoco_velocity_indices()[6:]
    np.testing.assert_allclose(sim.data.qfrc_actuator[dofs], applied)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joint_positions": np.zeros(3)}, "joint_positions"),
        ({"joint_positions": np.full(12, np.nan)}, "joint_positions"),
        ({"joint_positions": np.full(12, 1.0)}, "FL_HAA"),
        ({"base_height": float("nan")}, "base_height"),
    ],
)
def test_bad_reset_raises(sim, kwargs, match):
    with pytest.raises(ValueError, match=match):
        sim.reset(**kwargs)


def test_bad_state_and_push_raise(sim):
    with pytest.raises(ValueError, match=r"q\[3:7\]"):
        sim.set_pinocchio_state(np.zeros(19))  # zero quaternion
    with pytest.raises(ValueError, match="v must"):
        sim.set_pinocchio_state(sim.pinocchio_configuration(), np.zeros(17))
    with pytest.raises(ValueError, match="force_world"):
        sim.apply_base_force(np.array([1.0, np.nan, 0.0]), 1.0)
    with pytest.raises(ValueError, match="until_time"):
        sim.apply_base_force(np.zeros(3), float("inf"))


def test_push_moves_base_and_is_cleared():
    pushed, still = SoloSim(), SoloSim()
    pushed.apply_base_force(np.array([0.0, 20.0, 0.0]), until_time=0.1)
    base = mujoco.mj_name2id(pushed.model, mujoco.mjtObj.mjOBJ_BODY, "base_link")
    for s in (pushed, still):
        _stand(s, 0.1)
    # Applied for exactly the 100 steps starting before t = 0.1 s, then cleared.
    assert np.all(pushed.data.xfrc_applied[base] == 0.0)
    _stand(pushed, 0.1)
    _stand(still, 0.1)
    rp, rs = pushed.read(), still.read()
    assert rp.base_position[1] - rs.base_position[1] > 0.01  # moved left (+y)
    assert abs(rp.base_position[0] - rs.base_position[0]) < 0.01


def test_push_impulse_over_one_call():
    """A push spanning one step() call: impulse 2 N x 0.05 s on a floating robot."""
    sim = SoloSim()
    sim.reset(base_height=2.0)
    sim.apply_base_force(np.array([2.0, 0.0, 0.0]), until_time=0.05)
    sim.step(np.zeros(N_JOINTS), 100)
    sim.read()
    mujoco.mj_subtreeVel(sim.model, sim.data)  # COM velocity of the whole robot
    momentum_x = 2.50000279 * sim.data.subtree_linvel[0, 0]
    np.testing.assert_allclose(momentum_x, 2.0 * 0.05, rtol=1e-6)


def test_warning_raises_runtime_error(sim, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs warnings to ./MUJOCO_LOG.TXT
    sim.reset()
    sim.data.qvel[:] = 1e12  # blows up the integrator: MuJoCo warns about bad qacc/qvel
    with pytest.raises(RuntimeError, match="mjWARN_BAD"):
        sim.step(np.zeros(N_JOINTS), 5)
    sim.reset()
    sim.step(np.zeros(N_JOINTS), 1)  # reset clears the warning state
