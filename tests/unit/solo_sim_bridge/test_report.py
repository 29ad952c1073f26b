"""solo-report: metric functions on synthetic arrays with known answers, and the whole report
(metrics.json, PNGs, report.html, a short video) on a fixture cut from the demo recording
(7.8..9.0 s of sim time, every 3rd tick: a cmd_vel change at 8.0 s and a duty-factor change
0.5 -> 0.65 at 8.5 s)."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from solo_msgs_py.robot import STANDING_JOINT_POSITIONS
from solo_sim_bridge.report import (
    CommandWindow,
    Recording,
    ReportConfig,
    angular_acceleration,
    command_windows,
    detect_fall,
    duty_factor_from_contacts,
    gait_segments,
    heading_frame_velocity,
    main,
    real_time_from_recording,
    swing_tracking,
    torque_jumps,
    torque_statistics,
    transition_comparison,
    transition_metrics,
    velocity_tracking,
)

FIXTURE = Path(__file__).parents[3] / "bags" / "fixtures" / "report_short.mcap"
DT = 0.002  # s, 500 Hz tick of the recordings
IDENTITY_XYZW = [0.0, 0.0, 0.0, 1.0]
PLOTS = ("velocity.png", "gait.png", "forces.png", "estimator.png", "torques.png")
TOP_KEYS = (
    "duration_s",
    "fall",
    "velocity_tracking",
    "estimator",
    "torques",
    "forces",
    "duty_factor",
    "gait_transitions",
    "real_time",
    "video",
    "swing_tracking",
)


def yaw_quaternions(yaw: np.ndarray, pitch: float = 0.0) -> np.ndarray:
    """(N, 4) xyzw of R = Rz(yaw) Ry(pitch)."""
    cz, sz = np.cos(yaw / 2), np.sin(yaw / 2)
    cy, sy = math.cos(pitch / 2), math.sin(pitch / 2)
    # q = qz * qy with qz = (0, 0, sz, cz), qy = (0, sy, 0, cy)
    return np.stack([-sz * sy, cz * sy, sz * cy, cz * cy], axis=1)


# --------------------------------------------------------------------------- frames
@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi / 2])
def test_heading_frame_velocity_removes_yaw_only(yaw: float) -> None:
    q = yaw_quaternions(np.array([yaw]))
    v_body = np.array([[0.3, -0.1, 0.0]])
    w_body = np.array([[0.0, 0.0, 0.8]])
    v_heading, yaw_rate = heading_frame_velocity(q, v_body, w_body)
    np.testing.assert_allclose(v_heading[0], [0.3, -0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(yaw_rate, [0.8], atol=1e-12)


def test_heading_frame_velocity_projects_pitched_body_velocity() -> None:
    # Pitched nose-down by 0.3 rad and yawed: body x velocity has a horizontal part cos(0.3)
    # along the heading and a vertical part.
    q = yaw_quaternions(np.array([1.1]), pitch=0.3)
    v_heading, _ = heading_frame_velocity(q, np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 3)))
    np.testing.assert_allclose(v_heading[0], [math.cos(0.3), 0.0, -math.sin(0.3)], atol=1e-12)


def test_heading_frame_velocity_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="linear_body"):
        heading_frame_velocity([IDENTITY_XYZW], [[np.nan, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match="quaternion_xyzw"):
        heading_frame_velocity([[0.0, 0.0, 1.0]], [[0.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])


# --------------------------------------------------------------------------- velocity windows
def test_command_windows_from_change_times() -> None:
    cmd_t = np.array([0.0, 1.0, 1.5, 3.0, 3.0, 9.0])
    cmd = np.array(
        [[0, 0, 0], [0.3, 0, 0], [0.3, 0, 0], [0, 0.2, 0], [0, 0.2, 0.5], [1, 1, 1]], dtype=float
    )
    windows = command_windows(cmd_t, cmd, t_end=5.0)
    assert windows == [
        CommandWindow(0.0, 1.0, (0.0, 0.0, 0.0)),
        CommandWindow(1.0, 3.0, (0.3, 0.0, 0.0)),  # the repeat at 1.5 s opens no window
        CommandWindow(3.0, 5.0, (0.0, 0.2, 0.5)),  # two commands in one tick: the last holds
    ]


def test_velocity_tracking_skips_the_transient() -> None:
    t = np.arange(0.0, 4.0, DT)
    v = np.zeros((len(t), 2))
    wz = np.zeros(len(t))
    # Window 1 [1, 4): vx settles at 0.27 after a wild transient in its first 0.5 s.
    v[t >= 1.0, 0] = 0.27
    v[(t >= 1.0) & (t < 1.5), 0] = 5.0
    wz[t >= 1.0] = 0.5
    windows = [CommandWindow(0.0, 1.0, (0.0, 0.0, 0.0)), CommandWindow(1.0, 4.0, (0.3, 0.0, 0.6))]
    rows = velocity_tracking(windows, t, v, wz, transient_s=0.5)
    assert rows[0]["linear_relative_error"] is None  # zero command: no relative error
    assert rows[0]["yaw_rate_relative_error"] is None
    np.testing.assert_allclose(rows[0]["vx"], 0.0)
    np.testing.assert_allclose([rows[1]["vx"], rows[1]["vy"], rows[1]["wz"]], [0.27, 0.0, 0.5])
    np.testing.assert_allclose(rows[1]["linear_relative_error"], 0.1, rtol=1e-9)
    np.testing.assert_allclose(rows[1]["yaw_rate_relative_error"], 0.1 / 0.6, rtol=1e-9)
    assert rows[1]["samples"] == int(round(2.5 / DT))


def test_velocity_tracking_window_shorter_than_transient_has_no_mean() -> None:
    t = np.arange(0.0, 1.0, DT)
    rows = velocity_tracking(
        [CommandWindow(0.0, 0.3, (0.2, 0.0, 0.0))], t, np.zeros((len(t), 2)), np.zeros(len(t)), 0.5
    )
    assert rows[0]["samples"] == 0 and rows[0]["vx"] is None


# --------------------------------------------------------------------------- duty factor
@pytest.mark.parametrize("beta", [0.5, 0.6, 0.75])
def test_duty_factor_from_contacts_of_a_square_wave(beta: float) -> None:
    period = 0.3  # s
    t = np.arange(0.0, 3.0, DT)
    phase = np.mod(t / period + 1e-9, 1.0)
    flags = np.stack([phase < beta, phase >= 1 - beta, np.ones_like(t, bool), t < 0], axis=1)
    measured = duty_factor_from_contacts(t, flags, 0.0, 3.0)
    np.testing.assert_allclose(measured, [beta, beta, 1.0, 0.0], atol=DT / period)


def test_duty_factor_uses_only_the_window() -> None:
    t = np.arange(0.0, 2.0, DT)
    flags = np.repeat((t >= 1.0)[:, None], 4, axis=1)
    np.testing.assert_allclose(duty_factor_from_contacts(t, flags, 1.0, 2.0), np.ones(4))
    np.testing.assert_allclose(duty_factor_from_contacts(t, flags, 0.5, 1.5), np.full(4, 0.5))
    assert duty_factor_from_contacts(t, flags, 5.0, 6.0) is None
    with pytest.raises(ValueError, match="in_contact"):
        duty_factor_from_contacts(t, flags[:, :3], 0.0, 1.0)


def test_gait_segments_find_a_blended_duty_factor_change() -> None:
    t = np.arange(0.0, 4.0, DT)
    duty = np.where(t < 2.0, 0.5, np.minimum(0.65, 0.5 + (t - 2.0)))  # ramp over 0.15 s
    duty[0] = 1.0  # the start-up tick (stand) is no transition
    phase = np.mod(np.stack([t, t + 0.5, t + 0.5, t], axis=1) / 0.3, 1.0)
    events, windows = gait_segments(t, duty, phase, merge_s=0.05, min_window_s=0.3)
    assert len(events) == 1
    np.testing.assert_allclose([events[0].t_start, events[0].t_end], [2.0, 2.15], atol=1.5 * DT)
    np.testing.assert_allclose([events[0].duty_before, events[0].duty_after], [0.5, 0.65])
    np.testing.assert_allclose([w.duty_factor for w in windows], [0.5, 0.65])
    np.testing.assert_allclose(windows[0].offsets, [0.5 / 0.3 % 1, 0.5 / 0.3 % 1, 0.0], atol=1e-9)


# --------------------------------------------------------------------------- transitions
def test_torque_jumps_are_the_largest_joint_step() -> None:
    tau = np.zeros((4, 12))
    tau[1, 3] = 0.5
    tau[2, 3] = -1.0
    tau[2, 7] = 0.2
    np.testing.assert_allclose(torque_jumps(tau), [0.5, 1.5, 1.0])
    with pytest.raises(ValueError, match="tau"):
        torque_jumps(np.zeros((4, 11)))


def test_angular_acceleration_of_a_ramp() -> None:
    t = np.arange(0.0, 1.0, DT)
    w = np.stack([2.0 * t, -3.0 * t, np.zeros_like(t)], axis=1)
    alpha = angular_acceleration(t, w, filter_s=0.02)
    inner = slice(20, -20)  # the moving mean shrinks its window at the edges
    np.testing.assert_allclose(alpha[inner], np.tile([2.0, -3.0, 0.0], (len(t) - 40, 1)), atol=1e-9)


def test_transition_metrics_compare_with_steady_walking() -> None:
    from solo_sim_bridge.report import GaitEvent

    t = np.arange(0.0, 5.0, DT)
    alpha = np.full(len(t), 10.0)
    alpha[np.argmin(np.abs(t - 3.2))] = 80.0  # inside the +-0.5 s window of a change at 3 s
    alpha[np.argmin(np.abs(t - 2.0))] = 30.0  # steady reference [1.5, 2.5]
    alpha[np.argmin(np.abs(t - 1.0))] = 99.0  # before the reference window: ignored
    tau = np.zeros((len(t), 12))
    tau[t >= 3.1, 0] = 1.2  # one step of 1.2 Nm after the change
    event = GaitEvent(3.0, 3.1, 0.5, 0.65, (0.5, 0.5, 0.0), (0.5, 0.35, 0.85))
    (row,) = transition_metrics([event], t, alpha, t, torque_jumps(tau), 0.5, 1.0)
    assert row["peak_angular_acceleration"] == 80.0
    assert row["steady_peak_angular_acceleration"] == 30.0
    np.testing.assert_allclose(row["ratio_angular_acceleration"], 80.0 / 30.0)
    np.testing.assert_allclose(row["peak_torque_jump_nm"], 1.2)
    assert row["steady_peak_torque_jump_nm"] == 0.0 and row["ratio_torque_jump"] is None
    np.testing.assert_allclose(row["steady_window"], [1.5, 2.5])


def _signals(t: np.ndarray, alpha: np.ndarray, tau: np.ndarray):
    from solo_sim_bridge.report import TransitionSignals

    return TransitionSignals(t, alpha, t, torque_jumps(tau), DT)


def test_transition_comparison_measures_both_runs_over_one_window() -> None:
    from solo_sim_bridge.report import GaitEvent

    t = np.arange(0.0, 6.0, DT)
    blend = GaitEvent(3.0, 3.4, 0.5, 0.75, (0.5, 0.5, 0.0), (0.5, 0.25, 0.75))
    switch = GaitEvent(3.0 + DT, 3.0 + 2 * DT, 0.5, 0.75, (0.5, 0.5, 0.0), (0.5, 0.25, 0.75))
    alpha_blend = np.full(len(t), 10.0)
    alpha_blend[np.argmin(np.abs(t - 3.7))] = 50.0
    alpha_switch = np.full(len(t), 20.0)
    # 3.8 s is outside the switch's own window (its end + 0.5 s) but inside the shared one
    # (the blend's end + 0.5 s): the switch's peak counts there too.
    alpha_switch[np.argmin(np.abs(t - 3.8))] = 70.0
    tau = np.zeros((len(t), 12))
    tau[t >= 3.2, 2] = 0.4
    (own,) = transition_metrics([switch], t, alpha_switch, t, torque_jumps(tau), 0.5, 1.0)
    assert own["peak_angular_acceleration"] == 20.0

    result = transition_comparison(
        [blend], _signals(t, alpha_blend, tau), [switch], _signals(t, alpha_switch, 2 * tau), 0.5
    )
    assert result["unpaired_this"] == 0 and result["unpaired_other"] == 0
    (row,) = result["rows"]
    np.testing.assert_allclose(row["window"], [2.5, 3.9])
    this, other = row["this"], row["other"]
    assert (this["kind"], other["kind"]) == ("blend", "switch")
    np.testing.assert_allclose([this["duration_s"], other["duration_s"]], [0.4, DT])
    assert (this["peak_angular_acceleration"], other["peak_angular_acceleration"]) == (50.0, 70.0)
    np.testing.assert_allclose(
        [this["peak_torque_jump_nm"], other["peak_torque_jump_nm"]], [0.4, 0.8]
    )
    mask = (t >= 2.5) & (t <= 3.9)
    np.testing.assert_allclose(
        this["rms_angular_acceleration"], np.sqrt(np.mean(alpha_blend[mask] ** 2))
    )
    assert 10.0 < this["rms_angular_acceleration"] < 11.0


def test_transition_comparison_pairs_the_nearest_change_once() -> None:
    from solo_sim_bridge.report import GaitEvent

    t = np.arange(0.0, 10.0, DT)
    signals = _signals(t, np.ones(len(t)), np.zeros((len(t), 12)))

    def change(t0: float) -> GaitEvent:
        return GaitEvent(t0, t0 + 0.3, 0.5, 0.6, (0.5, 0.5, 0.0), (0.5, 0.45, 0.95))

    ours = [change(2.0), change(5.0), change(8.0)]
    theirs = [change(2.05), change(1.98), change(6.0)]  # 1.98 is the nearer one to 2.0
    result = transition_comparison(ours, signals, theirs, signals, 0.5)
    (row,) = result["rows"]
    assert row["this"]["t_start"] == 2.0 and row["other"]["t_start"] == 1.98
    np.testing.assert_allclose(row["window"], [1.48, 2.8])
    assert result["unpaired_this"] == 2  # 5.0 and 8.0: nothing within 0.1 s
    assert result["unpaired_other"] == 2  # 2.05 (2.0 is taken) and 6.0


# --------------------------------------------------------------------------- others
def test_detect_fall_by_height_and_by_tilt() -> None:
    t = np.arange(0.0, 2.0, DT)
    pos = np.zeros((len(t), 3))
    pos[:, 2] = np.where(t < 1.2, 0.24, 0.05)
    q = np.tile(IDENTITY_XYZW, (len(t), 1))
    fall = detect_fall(t, pos, q, 0.1, 1.0)
    assert fall.fell
    np.testing.assert_allclose(fall.fall_time_s, 1.2, atol=DT)
    pos[:, 2] = 0.24
    q = yaw_quaternions(np.zeros(len(t)), pitch=0.0)
    q[t >= 0.5] = yaw_quaternions(np.zeros(1), pitch=1.2)[0]
    fall = detect_fall(t, pos, q, 0.1, 1.0)
    np.testing.assert_allclose([fall.fall_time_s, fall.max_tilt_rad], [0.5, 1.2], atol=1e-9)
    fall = detect_fall(t, pos, np.tile(IDENTITY_XYZW, (len(t), 1)), 0.1, 1.0)
    assert not fall.fell and fall.fall_time_s is None


def test_torque_statistics_count_saturation() -> None:
    tau = np.zeros((10, 12))
    tau[:3, 2] = 2.7
    tau[5, 2] = -2.7
    tau[:, 4] = 1.0
    stats = torque_statistics(tau, 2.7, 1e-3)
    assert stats["fraction_at_limit"]["FL_KFE"] == 0.4
    assert stats["fraction_at_limit"]["FR_HFE"] == 0.0
    assert stats["max_abs_nm"]["FR_HFE"] == 1.0
    assert stats["fraction_ticks_any_at_limit"] == 0.4


@pytest.mark.parametrize(
    ("field", "value"), [("transient_s", -1.0), ("fall_tilt_rad", 0.0), ("steady_window_s", "x")]
)
def test_report_config_rejects_bad_values(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        ReportConfig(**{field: value})


# --------------------------------------------------------------------------- whole report
def _swing_recording(n: int, yaw: float, offset: np.ndarray) -> Recording:
    """``n`` ticks standing at the standing pose, turned by ``yaw``, at (1, 2, 0.24) m; FL
    and HR in mid-swing with references at their feet plus ``offset`` (4, 3) m, odom."""
    from solo_swing.kinematics import all_foot_positions

    t = np.arange(n) * DT
    rot = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    position = np.array([1.0, 2.0, 0.24])
    feet = position + all_foot_positions(STANDING_JOINT_POSITIONS) @ rot.T
    fields = {f.name: np.zeros((0,)) for f in Recording.__dataclass_fields__.values()}
    del fields["truncated"]
    fields.update(
        truth_t=t,
        joint_t=t,
        joint_q=np.tile(STANDING_JOINT_POSITIONS, (n, 1)),
        est_t=t,
        est_position=np.tile(position, (n, 1)),
        est_quaternion=yaw_quaternions(np.full(n, yaw)),
        plan_t=t,
        plan_in_stance=np.tile([False, True, True, False], (n, 1)),
        plan_swing_progress=np.tile([0.5, 0.0, 0.0, 0.5], (n, 1)),
        plan_foot_ref=np.tile(feet + offset, (n, 1, 1)),
    )
    return Recording(**fields)


def test_swing_tracking_is_zero_on_the_reference_in_any_heading() -> None:
    result = swing_tracking(_swing_recording(10, 0.9, np.zeros((4, 3))))
    assert result["samples"] == 20  # two legs in swing, 10 ticks
    assert result["rms_m"] < 1e-12
    assert result["rms_per_leg_m"]["FR"] is None  # in stance: not counted


def test_swing_tracking_measures_an_offset_per_leg() -> None:
    offset = np.zeros((4, 3))
    offset[0] = [0.0, 0.0, 0.03]  # FL 3 cm high
    offset[1] = [1.0, 1.0, 1.0]  # FR is in stance: its reference does not count
    result = swing_tracking(_swing_recording(10, -0.4, offset))
    np.testing.assert_allclose(result["rms_per_leg_m"]["FL"], 0.03, atol=1e-12)
    np.testing.assert_allclose(result["rms_per_leg_m"]["HR"], 0.0, atol=1e-12)
    np.testing.assert_allclose(result["rms_m"], 0.03 / math.sqrt(2), atol=1e-12)
    np.testing.assert_allclose(result["rms_xyz_m"], [0.0, 0.0, 0.03 / math.sqrt(2)], atol=1e-12)


def test_swing_tracking_without_a_leg_mid_swing_is_none() -> None:
    rec = _swing_recording(5, 0.0, np.zeros((4, 3)))
    early = Recording(**{**rec.__dict__, "plan_swing_progress": np.full((5, 4), 0.05)})
    assert swing_tracking(early) is None


def test_report_on_the_fixture_bag(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert main([str(FIXTURE), "--out", str(tmp_path), "--no-video", "--json"]) == 0
    last_line = capsys.readouterr().out.strip().splitlines()[-1]
    printed = json.loads(last_line)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert printed == metrics
    for key in TOP_KEYS:
        assert key in metrics, key
    np.testing.assert_allclose(metrics["duration_s"], 1.2, atol=0.01)
    assert metrics["fall"]["fell"] is False
    cmds = [(w["cmd_vx"], w["cmd_vy"]) for w in metrics["velocity_tracking"]]
    assert cmds == [(0.0, 0.2), (0.25, 0.0)]
    np.testing.assert_allclose(metrics["velocity_tracking"][1]["vx"], 0.25, atol=0.03)
    (change,) = metrics["gait_transitions"]
    np.testing.assert_allclose([change["t_start"], change["duty_after"]], [8.5, 0.65], atol=0.01)
    assert change["peak_torque_jump_nm"] > 0.0
    assert [d["planned_duty_factor"] for d in metrics["duty_factor"]] == [0.5, 0.65]
    assert metrics["estimator"]["height_rmse_m"] < 0.01
    assert metrics["swing_tracking"]["samples"] > 100
    assert 0.0 < metrics["swing_tracking"]["rms_m"] < 0.01  # 2.0 mm measured
    assert metrics["video"]["status"] == "skipped"
    # No launcher summary next to it: the real-time factor from the recorder's receive times
    # (1.2 s of sim time received over 3.785 s of wall time).
    assert metrics["real_time"]["source"] == "recording"
    np.testing.assert_allclose(metrics["real_time"]["real_time_factor"], 0.317, atol=0.001)
    for name in PLOTS:
        assert (tmp_path / name).stat().st_size > 10_000, name
    page = (tmp_path / "report.html").read_text()
    assert all(f"src='{name}'" in page for name in PLOTS)


def test_report_compares_with_another_bag(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "report"
    assert main([str(FIXTURE), "--out", str(out), "--no-video", "--compare", str(FIXTURE)]) == 0
    printed = capsys.readouterr().out
    comparison = json.loads((out / "metrics.json").read_text())["transition_comparison"]
    assert comparison["other_bag"] == str(FIXTURE)
    (row,) = comparison["rows"]  # the fixture's 0.5 -> 0.65 change against itself
    assert row["this"] == row["other"]
    assert row["this"]["kind"] == "blend" and row["this"]["duty_after"] == 0.65
    np.testing.assert_allclose(row["window"][0], row["this"]["t_start"] - 0.5)
    assert "gait changes against" in printed and "this blend" in printed
    assert "Gait transitions against" in (out / "report.html").read_text()


def test_report_compare_names_a_missing_bag(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    missing = tmp_path / "nope.mcap"
    assert main([str(FIXTURE), "--out", str(tmp_path), "--compare", str(missing)]) == 2
    assert f"--compare: no such file: {missing}" in capsys.readouterr().err
    assert not (tmp_path / "metrics.json").exists()


def test_report_video_of_half_a_second(tmp_path: Path) -> None:
    assert main([str(FIXTURE), "--out", str(tmp_path), "--video-seconds", "0.5"]) == 0
    video = json.loads((tmp_path / "metrics.json").read_text())["video"]
    if video["status"] == "unavailable":
        pytest.skip(f"offscreen rendering impossible on this machine: {video['message']}")
    assert video["status"] == "ok", video
    assert video["frames"] == 16  # 0.5 s at 30 fps, both ends included
    assert (tmp_path / "video.mp4").stat().st_size > 10_000
    import imageio.v2 as imageio

    frame = imageio.imread(tmp_path / "frame.png")
    assert frame.shape == (480, 640, 3)
    # The robot (light grey meshes) is in view: not a uniform image.
    assert frame.std() > 10.0


def test_report_reads_the_launcher_summary_and_a_truncated_bag(tmp_path: Path) -> None:
    bag = tmp_path / "run.mcap"
    data = FIXTURE.read_bytes()
    bag.write_bytes(data[: len(data) // 2])  # the recorder was killed half way
    paced = {
        "from_sim_time_s": 3.0,
        "sim_time_s": 11.0,
        "wall_time_s": 44.0,
        "real_time_factor": 0.25,
    }
    summary = {
        "bridge": {
            "real_time_factor": 0.29,
            "wall_time_s": 48.4,
            "sim_time_s": 14.0,
            "paced": paced,
        }
    }
    (tmp_path / "run.json").write_text(json.dumps(summary))
    out = tmp_path / "report"
    assert main([str(bag), "--out", str(out), "--no-video"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["bag_truncated"] is True
    assert 0.1 < metrics["duration_s"] < 1.0
    assert metrics["real_time"]["real_time_factor"] == 0.29  # the bridge's, not the bag's
    assert metrics["real_time"]["source"] == "launcher summary"
    assert metrics["real_time"]["paced"] == paced


def _truth_only_recording(stamps: np.ndarray, receive: np.ndarray) -> Recording:
    fields = {f.name: np.zeros((0,)) for f in Recording.__dataclass_fields__.values()}
    del fields["truncated"]
    fields.update(truth_t=stamps, truth_receive_t=receive)
    return Recording(**fields)


def test_real_time_from_the_receive_times() -> None:
    stamps = np.arange(101) * DT  # 0.2 s of sim time
    half_speed = _truth_only_recording(stamps, 1.8e9 + 2.0 * stamps)
    result = real_time_from_recording(half_speed)
    assert result is not None
    assert (result["real_time_factor"], result["wall_time_s"], result["sim_time_s"]) == (
        0.5,
        0.4,
        0.2,
    )
    # Publish time = log time (a bag written without receive times): no factor rather than
    # a made-up 1.0; nor from fewer than two samples or a wall clock that did not advance.
    assert real_time_from_recording(_truth_only_recording(stamps, stamps.copy())) is None
    assert real_time_from_recording(_truth_only_recording(stamps[:1], stamps[:1] + 5.0)) is None
    assert real_time_from_recording(_truth_only_recording(stamps, np.full(101, 1.8e9))) is None
    assert real_time_from_recording(_truth_only_recording(stamps, np.zeros(0))) is None


def test_report_of_a_bag_without_receive_times_has_no_real_time_factor(tmp_path: Path) -> None:
    from solo_sim_bridge.bag import BagWriter, iter_raw_messages

    copy = tmp_path / "copy.mcap"
    writer = BagWriter(copy)
    with open(FIXTURE, "rb") as f:
        for raw in iter_raw_messages(f):
            writer.add_topic(raw.topic, raw.type_name)
            writer.write(raw.topic, raw.data, log_time_ns=raw.log_time_ns)  # publish = log
    writer.close()
    out = tmp_path / "report"
    assert main([str(copy), "--out", str(out), "--no-video"]) == 0
    assert json.loads((out / "metrics.json").read_text())["real_time"] is None


def test_report_refuses_a_bag_without_ground_truth(tmp_path: Path) -> None:
    from solo_sim_bridge.bag import BagWriter

    empty = tmp_path / "empty.mcap"
    BagWriter(empty).close()
    assert main([str(empty), "--out", str(tmp_path / "r"), "--no-video"]) == 2
    assert main([str(tmp_path / "missing.mcap"), "--no-video"]) == 2


@pytest.mark.parametrize("content", [b"", b"not a bag at all", b"%PDF-1.4 something"])
def test_report_names_a_file_that_is_not_mcap(
    tmp_path: Path, content: bytes, capsys: pytest.CaptureFixture
) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(content)
    assert main([str(junk), "--out", str(tmp_path / "r"), "--no-video"]) == 2
    assert f"{junk} is not an MCAP file" in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_redraws_on_a_terminal_and_logs_quarters_elsewhere() -> None:
    from solo_sim_bridge.report_plots import ProgressBar

    log = io.StringIO()  # a file or a pipe: not a terminal
    bar = ProgressBar("reading bag", log)
    for k in range(101):
        bar.update(k / 100)
    bar.close()
    assert "\r" not in log.getvalue()
    assert log.getvalue().splitlines() == [f"reading bag: {p} %" for p in (0, 25, 50, 75, 100)]
    short = io.StringIO()
    cut = ProgressBar("rendering", short)
    cut.update(0.6)
    cut.close()  # stopped at 60 %: no 100 % line
    assert short.getvalue().splitlines() == ["rendering: 50 %"]

    terminal = _Terminal()
    bar = ProgressBar("rendering", terminal)
    bar.update(0.5)
    bar.close()
    assert terminal.getvalue().startswith("\rrendering    [###############...............]  50.0 %")
    assert terminal.getvalue().endswith("\n")
