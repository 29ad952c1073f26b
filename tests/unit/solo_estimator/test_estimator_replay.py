"""Offline replay of the estimator (``solo_estimator.replay``).

The fixture ``bags/fixtures/trot_short.mcap`` is sim time 0.90 .. 1.33 s of a 6 s trot recording
(stand, then 0.25 m/s from t = 1.0 s): /joint_states, /imu, /gait/plan, /sim/ground_truth and
/state_estimate copied message by message with ``solo_sim_bridge.bag.BagWriter`` (the full
1.5 s the brief suggested is ~960 kB; 0.43 s fits the 300 kB budget). The live estimator had
been running since t = 0, the offline one starts at 0.90 s, so the two agree only after a short
start-up transient (measured: max 31.7 mm/s velocity difference in the first 40 ms; from 0.1 s on
3.7 µm, 9.3 µm/s, 1.7e-5 rad).
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from solo_estimator.base_kf import BaseKalmanFilterConfig
from solo_estimator.estimator import StateEstimator, StateEstimatorConfig
from solo_estimator.replay import (
    EXIT_INPUT_ERROR,
    FULL_TRUST,
    SETTLING_TIME_S,
    PlanLog,
    ReplayInputError,
    ReplayStatus,
    Trajectory,
    apply_config_overrides,
    compare_estimates,
    compute_metrics,
    contact_trust_for_tick,
    load_recording,
    main,
    run_estimator,
    walking_start_s,
)
from solo_sim_bridge.bag import BagWriter, iter_raw_messages

REPO = Path(__file__).resolve().parents[3]
FIXTURE = REPO / "bags" / "fixtures" / "trot_short.mcap"
FIXTURE_START_S = 0.9  # s, first tick of the fixture
WALK_START_S = 1.0  # s, first gait plan with a non-zero command in the fixture
PERIOD_NS = 2_000_000  # ns, control period of the recording
# Offline vs recorded after SETTLING_TIME_S, ~5x the measured 3.7e-6 m, 9.3e-6 m/s, 1.7e-5 rad.
REPRO_POSITION_M = 2e-5
REPRO_VELOCITY_M_S = 5e-5
REPRO_ORIENTATION_RAD = 1e-4
TRANSIENT_VELOCITY_M_S = 0.05  # m/s, bound on the start-up difference (measured 0.0317)


# --------------------------------------------------------------------------- synthetic metrics
def straight_line(n=101, dt_ns=PERIOD_NS, speed=1.0):
    """Truth: the base moves along world x at ``speed`` m/s, level, 0.25 m high."""
    stamp = np.arange(n, dtype=np.int64) * dt_ns
    t = stamp / 1e9
    position = np.column_stack([speed * t, np.zeros(n), np.full(n, 0.25)])
    return Trajectory(
        stamp_ns=stamp,
        position=position,
        quaternion_xyzw=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        linear_velocity_body=np.tile([speed, 0.0, 0.0], (n, 1)),
    )


def test_metrics_of_known_errors():
    truth = straight_line()
    n = len(truth)
    t = truth.t
    odom_offset = np.array([1.0, -2.0, 0.0])  # m, odom origin: must not count as drift
    drift_rate = np.array([0.03, -0.04, 0.0])  # m/s: 0.05 m/s, 10 mm over the 0.2 s
    height_error = np.where(np.arange(n) % 2 == 0, 0.002, -0.002)  # m, RMS 2 mm
    roll = 0.01  # rad, constant
    estimate = Trajectory(
        stamp_ns=truth.stamp_ns,
        position=truth.position
        + odom_offset
        + np.outer(t, drift_rate)
        + np.column_stack([np.zeros((n, 2)), height_error]),
        quaternion_xyzw=np.tile(Rotation.from_euler("x", roll).as_quat(), (n, 1)),
        linear_velocity_body=truth.linear_velocity_body + [0.03, 0.04, 0.0],
    )
    m = compute_metrics(estimate, truth)
    assert m.n_samples == n
    np.testing.assert_allclose([m.t_start_s, m.t_end_s], [0.0, 0.2])
    np.testing.assert_allclose(m.velocity_rmse_m_s, 0.05, rtol=1e-12)
    np.testing.assert_allclose(m.velocity_rmse_axes_m_s, [0.03, 0.04, 0.0], atol=1e-12)
    np.testing.assert_allclose(m.height_rmse_m, 0.002, rtol=1e-12)
    np.testing.assert_allclose(m.xy_drift_end_m, 0.05 * 0.2, rtol=1e-9)
    np.testing.assert_allclose(m.distance_travelled_m, 0.2, rtol=1e-12)
    np.testing.assert_allclose(m.roll_rmse_rad, roll, rtol=1e-9)
    np.testing.assert_allclose(m.pitch_rmse_rad, 0.0, atol=1e-12)


def test_metrics_use_the_common_stamps_after_t_from():
    truth = straight_line(n=101)
    # The estimate lacks the first 10 ticks; its velocity error is 0.1 m/s in y after 0.1 s.
    error = np.where(truth.t[10:, None] >= 0.1, [0.0, 0.1, 0.0], 0.0)
    estimate = Trajectory(
        stamp_ns=truth.stamp_ns[10:],
        position=truth.position[10:],
        quaternion_xyzw=truth.quaternion_xyzw[10:],
        linear_velocity_body=truth.linear_velocity_body[10:] + error,
    )
    whole = compute_metrics(estimate, truth)
    assert whole.n_samples == 91
    np.testing.assert_allclose(whole.velocity_rmse_m_s, 0.1 * np.sqrt(51 / 91), rtol=1e-12)
    late = compute_metrics(estimate, truth, t_from_s=0.1)
    assert late.n_samples == 51
    np.testing.assert_allclose(late.t_start_s, 0.1)
    np.testing.assert_allclose(late.velocity_rmse_m_s, 0.1, rtol=1e-12)
    np.testing.assert_allclose(late.xy_drift_end_m, 0.0, atol=1e-15)


def test_roll_and_pitch_errors_are_separated_and_wrapped():
    truth = straight_line(n=3)
    # Truth yawed by +179 deg, estimate by -179 deg: a 2 deg yaw error must not leak into roll
    # or pitch, and the pitch error of 0.02 rad is seen as such.
    truth = Trajectory(
        truth.stamp_ns,
        truth.position,
        np.tile(Rotation.from_euler("ZYX", [np.radians(179), 0.0, 0.0]).as_quat(), (3, 1)),
        truth.linear_velocity_body,
    )
    estimate = Trajectory(
        truth.stamp_ns,
        truth.position,
        np.tile(Rotation.from_euler("ZYX", [np.radians(-179), 0.02, 0.0]).as_quat(), (3, 1)),
        truth.linear_velocity_body,
    )
    m = compute_metrics(estimate, truth)
    np.testing.assert_allclose(m.pitch_rmse_rad, 0.02, rtol=1e-9)
    np.testing.assert_allclose(m.roll_rmse_rad, 0.0, atol=1e-12)


def test_metrics_need_two_common_stamps():
    truth = straight_line(n=5)
    with pytest.raises(ValueError, match="share 0 stamps after t = 1.0 s"):
        compute_metrics(truth, truth, t_from_s=1.0)


def test_trajectory_rejects_bad_arrays():
    truth = straight_line(n=4)
    with pytest.raises(ValueError, match="position must have shape"):
        Trajectory(truth.stamp_ns, truth.position[:3], truth.quaternion_xyzw, truth.t[:, None])
    with pytest.raises(ValueError, match="strictly increasing"):
        Trajectory(
            truth.stamp_ns[::-1],
            truth.position,
            truth.quaternion_xyzw,
            truth.linear_velocity_body,
        )
    bad = truth.linear_velocity_body.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="linear_velocity_body contains NaN"):
        Trajectory(truth.stamp_ns, truth.position, truth.quaternion_xyzw, bad)


def test_compare_estimates_ignores_the_odom_origin_but_not_height():
    a = straight_line(n=11)
    b = Trajectory(
        a.stamp_ns,
        a.position + [0.5, 0.5, 0.001],
        a.quaternion_xyzw,
        a.linear_velocity_body + [0.0, 0.0, 0.002],
    )
    diff = compare_estimates(a, b)
    assert diff.n_samples == 11
    np.testing.assert_allclose(diff.max_position_m, 0.001, rtol=1e-9)
    np.testing.assert_allclose(diff.max_velocity_m_s, 0.002, rtol=1e-9)
    np.testing.assert_allclose(diff.max_orientation_rad, 0.0, atol=1e-12)


# --------------------------------------------------------------------------- contact trust
@pytest.fixture()
def plans():
    """Plans at 0, 2 and 6 ms (the one of 4 ms lost), each with its own trust."""
    return PlanLog(
        stamp_ns=np.array([0, 2_000_000, 6_000_000], dtype=np.int64),
        contact_trust=np.array([[0.1] * 4, [0.2] * 4, [0.6] * 4]),
        command=np.zeros((3, 3)),
    )


@pytest.mark.parametrize(
    ("tick_ns", "expected"),
    [
        (0, FULL_TRUST),  # no plan before the first tick
        (2_000_000, [0.1] * 4),  # the previous tick's plan
        (4_000_000, [0.2] * 4),
        (6_000_000, [0.2] * 4),  # the plan of 4 ms is missing: the latest one before 6 ms
        (8_000_000, [0.6] * 4),
    ],
)
def test_contact_trust_is_the_previous_ticks_plan(plans, tick_ns, expected):
    np.testing.assert_array_equal(contact_trust_for_tick(plans, tick_ns, PERIOD_NS), expected)


def test_walking_starts_at_the_first_nonzero_command(plans):
    assert walking_start_s(plans) is None
    command = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.25, 0.0, 0.0]])  # wz counts too
    moving = PlanLog(plans.stamp_ns, plans.contact_trust, command)
    assert walking_start_s(moving) == pytest.approx(0.002)


# --------------------------------------------------------------------------- config overrides
def test_config_overrides_set_nested_and_top_level_fields():
    config = apply_config_overrides(
        StateEstimatorConfig(),
        ["base.accel_noise_density=0.7", "rolling_feet=false", "max_dt_s=0.05"],
    )
    assert config.base == BaseKalmanFilterConfig(accel_noise_density=0.7)
    assert config.rolling_feet is False
    assert config.max_dt_s == 0.05


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("base.bogus=1", "unknown field 'bogus'"),
        ("rolling_feet=maybe", "expected true/false"),
        ("base.accel_noise_density=fast", "expected a number"),
        ("base.accel_noise_density=-1", "accel_noise_density must be finite and > 0"),
        ("base=1", "base is a group"),
        ("trot_short.mcap", "expected key=value"),
    ],
)
def test_bad_config_overrides_name_the_problem(override, message):
    with pytest.raises(ValueError, match=message):
        apply_config_overrides(StateEstimatorConfig(), [override])


# --------------------------------------------------------------------------- the fixture bag
@pytest.fixture(scope="module")
def replay():
    recording = load_recording(FIXTURE)
    return recording, run_estimator(recording)


def test_fixture_loads_every_tick(replay):
    recording, result = replay
    assert len(recording.sensors) == 216
    assert len(recording.plans) == 216
    assert len(recording.truth) == 216
    assert len(recording.recorded_estimate) == 216
    assert recording.skipped_messages == 0
    assert result.status is ReplayStatus.OK
    assert len(result.estimate) == 216
    assert recording.sensors.stamp_ns[0] == int(FIXTURE_START_S * 1e9)
    assert walking_start_s(recording.plans) == pytest.approx(WALK_START_S)


@pytest.mark.parametrize("t_from_s", [None, WALK_START_S])
def test_offline_estimate_tracks_the_truth(replay, t_from_s):
    recording, result = replay
    m = compute_metrics(result.estimate, recording.truth, t_from_s)
    assert m.velocity_rmse_m_s < 0.05
    assert m.height_rmse_m < 0.01
    assert m.xy_drift_end_m < 0.01
    assert m.roll_rmse_rad < np.radians(1.0)
    assert m.pitch_rmse_rad < np.radians(1.0)


def test_offline_estimate_reproduces_the_recorded_one(replay):
    recording, result = replay
    settled = compare_estimates(
        result.estimate, recording.recorded_estimate, FIXTURE_START_S + SETTLING_TIME_S
    )
    assert settled.n_samples == 166
    assert settled.max_position_m < REPRO_POSITION_M
    assert settled.max_velocity_m_s < REPRO_VELOCITY_M_S
    assert settled.max_orientation_rad < REPRO_ORIENTATION_RAD
    transient = compare_estimates(result.estimate, recording.recorded_estimate)
    assert transient.max_velocity_m_s < TRANSIENT_VELOCITY_M_S


def test_a_different_config_changes_the_estimate(replay):
    recording, result = replay
    config = apply_config_overrides(StateEstimatorConfig(), ["rolling_feet=false"])
    other = run_estimator(recording, config)
    diff = compare_estimates(result.estimate, other.estimate)
    assert diff.max_position_m > 10 * REPRO_POSITION_M


def velocity_rmse_with_skipped_ticks(recording, every: int, propagate: bool) -> float:
    """Body-velocity RMSE (m/s) after 0.1 s of an estimator that makes its full step on one
    tick in ``every`` only, as a realtime node that fell behind, and on the others integrates
    the IMU sample (``propagate``) or drops the tick."""
    sensors = recording.sensors
    truth = recording.truth
    truth = dict(zip(truth.stamp_ns.tolist(), truth.linear_velocity_body, strict=True))
    estimator = StateEstimator()
    errors = []
    for i, stamp in enumerate(sensors.stamp_ns.tolist()):
        t = stamp * 1e-9
        imu = (sensors.imu_quat_xyzw[i], sensors.gyro_body[i], sensors.accel_body[i])
        if i % every:
            if propagate:
                estimator.propagate(t, *imu)
            continue
        trust = contact_trust_for_tick(recording.plans, stamp, PERIOD_NS)
        estimate = estimator.step(t, sensors.q[i], sensors.dq[i], *imu, trust)
        if i >= 50:
            errors.append(estimate.linear_velocity_body - truth[stamp])
    return float(np.sqrt(np.mean(np.sum(np.square(errors), axis=1))))


def test_propagating_the_imu_of_skipped_ticks_keeps_the_every_tick_accuracy(replay):
    """Trotting, with seven ticks in eight skipped (16 ms gaps): integrating each skipped
    tick's IMU sample keeps the velocity error at the every-tick level (measured 3 mm/s
    against 5 mm/s), where dropping them lets it grow sevenfold (36 mm/s)."""
    recording, _ = replay
    every_tick = velocity_rmse_with_skipped_ticks(recording, 1, propagate=False)
    propagated = velocity_rmse_with_skipped_ticks(recording, 8, propagate=True)
    dropped = velocity_rmse_with_skipped_ticks(recording, 8, propagate=False)
    assert propagated < 1.5 * every_tick
    assert dropped > 3.0 * every_tick


# --------------------------------------------------------------------------- command line
def test_json_is_the_last_stdout_line(capsys, replay):
    recording, result = replay
    assert main([str(FIXTURE), "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    report = json.loads(lines[-1])
    assert "velocity RMSE" in "\n".join(lines[:-1])
    assert report["velocity_frame"] == "base_link"
    assert report["walking_from_s"] == pytest.approx(WALK_START_S)
    expected = compute_metrics(result.estimate, recording.truth, WALK_START_S)
    assert report["offline"]["walking"]["velocity_rmse_m_s"] == pytest.approx(
        expected.velocity_rmse_m_s
    )
    assert report["recorded"]["whole"]["height_rmse_m"] < 0.01
    assert report["offline_vs_recorded_settled"]["max_position_m"] < REPRO_POSITION_M


def test_plot_writes_a_png(tmp_path, capsys):
    out = tmp_path / "replay.png"
    assert main([str(FIXTURE), "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 10_000
    assert f"plot written to {out}" in capsys.readouterr().out


def copy_topics(destination: Path, topics: set[str]) -> Path:
    writer = BagWriter(destination)
    with open(FIXTURE, "rb") as f:
        for msg in iter_raw_messages(f):
            if msg.topic in topics:
                writer.add_topic(msg.topic, msg.type_name)
                writer.write(msg.topic, msg.data, msg.publish_time_ns, msg.log_time_ns)
    writer.close()
    return destination


def test_bag_without_optional_topics_replays_with_full_trust(tmp_path, capsys):
    bag = copy_topics(tmp_path / "sensors.mcap", {"/joint_states", "/imu", "/sim/ground_truth"})
    recording = load_recording(bag)
    assert recording.recorded_estimate is None
    assert len(recording.plans) == 0
    assert main([str(bag), "--json"]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["recorded"] is None
    assert report["walking_from_s"] is None
    assert report["offline"]["walking"] is None


@pytest.mark.parametrize(
    ("topics", "missing"),
    [
        ({"/imu", "/sim/ground_truth", "/gait/plan"}, "/joint_states"),
        ({"/joint_states", "/sim/ground_truth"}, "/imu"),
        ({"/joint_states", "/imu", "/state_estimate"}, "/sim/ground_truth"),
    ],
)
def test_missing_topic_is_a_clear_error(tmp_path, capsys, topics, missing):
    bag = copy_topics(tmp_path / "partial.mcap", topics)
    with pytest.raises(ReplayInputError, match=f"no usable {missing} messages"):
        load_recording(bag)
    assert main([str(bag)]) == EXIT_INPUT_ERROR
    err = capsys.readouterr().err
    assert f"error: {bag} has no usable {missing} messages" in err
    assert "Traceback" not in err


def test_corrupt_file_is_a_clear_error(tmp_path, capsys):
    bag = tmp_path / "junk.mcap"
    bag.write_bytes(b"not an mcap file at all")
    assert main([str(bag)]) == EXIT_INPUT_ERROR
    assert "error: cannot read" in capsys.readouterr().err


def test_missing_file_exits_2_without_a_traceback(tmp_path):
    missing = tmp_path / "nowhere.mcap"
    proc = subprocess.run(
        [sys.executable, "-m", "solo_estimator.replay", str(missing), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert proc.returncode == EXIT_INPUT_ERROR
    assert proc.stderr.strip() == f"error: no such bag file: {missing}"
    assert proc.stdout == ""
