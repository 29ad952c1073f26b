"""Plots, the HTML page and the offscreen video of ``solo-report`` (see :mod:`.report`).

Plots use matplotlib's object API (``Figure`` + Agg canvas, no pyplot, no global backend).

The video is rendered in a child process (``python -m solo_sim_bridge.report_plots render``):
MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first imported, so trying EGL and
then OSMesa needs a fresh interpreter each, and a crashing GL driver cannot take the report down.
"""

from __future__ import annotations

import argparse
import html
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from solo_msgs_py.robot import JOINT_NAMES, LEGS, TORQUE_LIMIT_NM

if TYPE_CHECKING:
    from solo_sim_bridge.report import Recording
    from solo_sim_bridge.scenario import Scenario

PLOT_DPI = 100  # dots per inch of the PNGs
VIDEO_SIZE = (640, 480)  # px, width x height of the MP4
GL_BACKENDS = ("egl", "osmesa")  # tried in this order when MUJOCO_GL is not set
RENDER_TIMEOUT_BASE_S = 60.0  # s of wall time a render child gets, plus per frame below
RENDER_TIMEOUT_PER_FRAME_S = 0.5  # s
STDERR_TAIL_CHARS = 400  # characters of a failed child's message quoted in the report
PROGRESS_WIDTH = 30  # characters of the progress bar
PROGRESS_MIN_INTERVAL_S = 0.2  # s of wall time between progress redraws
LEG_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


class ProgressBar:
    """Progress on stderr: ``update(fraction)``, then ``close()``.

    On a terminal, one line redrawn in place (at most every ``PROGRESS_MIN_INTERVAL_S``). Into
    a file or a pipe, where carriage returns would leave every redraw in the log, one line per
    quarter done instead (0, 25, 50, 75 and 100 %).
    """

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.interactive = bool(isatty()) if callable(isatty) else False
        self._last_draw = -float("inf")
        self._fraction = 0.0
        self._quarters_logged = -1  # non-interactive: the last quarter written

    def update(self, fraction: float) -> None:
        self._fraction = min(max(float(fraction), 0.0), 1.0)
        if not self.interactive:
            self._log_quarters()
            return
        now = time.monotonic()
        if now - self._last_draw >= PROGRESS_MIN_INTERVAL_S:
            self._last_draw = now
            self._draw()

    def _log_quarters(self) -> None:
        quarter = int(self._fraction * 4.0)
        if quarter > self._quarters_logged:
            self._quarters_logged = quarter
            self.stream.write(f"{self.label}: {25 * quarter} %\n")
            self.stream.flush()

    def _draw(self) -> None:
        filled = int(round(self._fraction * PROGRESS_WIDTH))
        bar = "#" * filled + "." * (PROGRESS_WIDTH - filled)
        self.stream.write(f"\r{self.label:12s} [{bar}] {100 * self._fraction:5.1f} %")
        self.stream.flush()

    def close(self) -> None:
        if not self.interactive:  # every quarter reached was written by update
            return
        self._draw()
        self.stream.write("\n")
        self.stream.flush()


# =========================================================================== plots
def _figure(rows: int, height_per_row: float = 2.0):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 0.6 + height_per_row * rows), dpi=PLOT_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, 1, sharex=True, squeeze=False)[:, 0]
    return fig, axes


def _mark_events(ax, metrics: dict[str, Any], scenario: Scenario | None) -> None:
    """Vertical lines at gait changes (grey dashes) and pushes (red) for orientation."""
    for e in metrics.get("gait_transitions", []):
        ax.axvline(e["t_start"], color="0.4", ls="--", lw=0.8)
    if scenario is not None:
        for p in scenario.pushes:
            ax.axvspan(p.t, p.t + p.duration, color="red", alpha=0.25, lw=0)


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    return path


def _intervals(t: np.ndarray, flags: np.ndarray) -> list[tuple[float, float]]:
    """(start, width) [s] of the runs of True in ``flags`` (K,), each sample held to the next."""
    if len(t) == 0:
        return []
    f = np.concatenate([[False], flags.astype(bool), [False]])
    edges = np.flatnonzero(np.diff(f.astype(int)))
    t_ext = np.append(t, t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.0))
    return [
        (float(t_ext[a]), float(t_ext[b] - t_ext[a]))
        for a, b in zip(edges[0::2], edges[1::2], strict=True)
    ]


def plot_velocity(rec: Recording, metrics: dict[str, Any], out: Path, scenario) -> Path:
    from solo_sim_bridge.report import heading_frame_velocity

    v, wz = heading_frame_velocity(rec.truth_quaternion, rec.truth_linear, rec.truth_angular)
    fig, axes = _figure(3)
    achieved = (v[:, 0], v[:, 1], wz)
    labels = ("vx [m/s]", "vy [m/s]", "wz [rad/s]")
    for k, ax in enumerate(axes):
        ax.plot(rec.truth_t, achieved[k], lw=0.7, color="tab:blue", label="achieved (truth)")
        if len(rec.cmd_t):
            t_cmd = np.append(rec.cmd_t, rec.t_end)
            ax.step(
                t_cmd,
                np.append(rec.cmd[:, k], rec.cmd[-1, k]),
                where="post",
                color="k",
                lw=1.5,
                label="commanded",
            )
        for w in metrics["velocity_tracking"]:
            key = ("vx", "vy", "wz")[k]
            if w[key] is not None:
                t0 = w["t_start"] + metrics["config"]["transient_s"]
                ax.hlines(
                    w[key],
                    t0,
                    w["t_end"],
                    color="tab:orange",
                    lw=2,
                    label="window mean" if w is metrics["velocity_tracking"][0] else None,
                )
        _mark_events(ax, metrics, scenario)
        ax.set_ylabel(labels[k])
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("Commanded vs achieved base velocity (heading frame)")
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "velocity.png")


def plot_gait(rec: Recording, metrics: dict[str, Any], out: Path, scenario) -> Path:
    threshold = metrics["config"]["contact_threshold_n"]
    fig, axes = _figure(1, height_per_row=3.0)
    ax = axes[0]
    for i in range(len(LEGS)):
        y = len(LEGS) - 1 - i
        if len(rec.plan_t):
            ax.broken_barh(
                _intervals(rec.plan_t, rec.plan_in_stance[:, i]),
                (y - 0.4, 0.8),
                facecolors="0.85",
                label="planned stance" if i == 0 else None,
            )
        if len(rec.contact_t):
            contact = rec.contact_force[:, i] > threshold
            ax.broken_barh(
                _intervals(rec.contact_t, contact),
                (y - 0.25, 0.5),
                facecolors=LEG_COLOURS[i],
                label="measured contact" if i == 0 else None,
            )
    _mark_events(ax, metrics, scenario)
    ax.set_yticks(range(len(LEGS)), list(reversed(LEGS)))
    ax.set_xlabel("sim time [s]")
    ax.set_title(f"Gait diagram: contacts (force > {threshold:g} N) over the planned stance (grey)")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out / "gait.png")


def plot_forces(rec: Recording, metrics: dict[str, Any], out: Path, scenario) -> Path:
    fig, axes = _figure(len(LEGS))
    for i, (leg, ax) in enumerate(zip(LEGS, axes, strict=True)):
        if len(rec.mpc_t):
            ax.plot(rec.mpc_t, rec.mpc_forces[:, i, 2], lw=0.8, color="tab:blue", label="MPC fz")
        if len(rec.contact_t):
            ax.plot(
                rec.contact_t,
                rec.contact_force[:, i],
                lw=0.6,
                color="tab:red",
                alpha=0.8,
                label="measured normal force",
            )
        _mark_events(ax, metrics, scenario)
        ax.set_ylabel(f"{leg} [N]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("Ground reaction forces: planned (MPC, world z) and measured normal")
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "forces.png")


def plot_estimator(rec: Recording, metrics: dict[str, Any], out: Path, scenario) -> Path:
    fig, axes = _figure(3)
    series = (
        ("z [m]", rec.truth_position[:, 2], rec.est_position[:, 2] if len(rec.est_t) else None),
        ("vx base [m/s]", rec.truth_linear[:, 0], rec.est_linear[:, 0] if len(rec.est_t) else None),
        ("vy base [m/s]", rec.truth_linear[:, 1], rec.est_linear[:, 1] if len(rec.est_t) else None),
    )
    for ax, (label, truth, est) in zip(axes, series, strict=True):
        ax.plot(rec.truth_t, truth, lw=0.8, color="k", label="ground truth")
        if est is not None:
            ax.plot(rec.est_t, est, lw=0.8, color="tab:green", alpha=0.8, label="estimate")
        _mark_events(ax, metrics, scenario)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title(
        "State estimate vs ground truth (height in odom/world, velocity in base_link)"
    )
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "estimator.png")


def plot_torques(rec: Recording, metrics: dict[str, Any], out: Path, scenario) -> Path:
    fig, axes = _figure(len(LEGS))
    for i, (leg, ax) in enumerate(zip(LEGS, axes, strict=True)):
        for j in range(3):
            k = 3 * i + j
            ax.plot(rec.joint_t, rec.joint_tau[:, k], lw=0.6, label=JOINT_NAMES[k])
        for sign in (-1, 1):
            ax.axhline(sign * TORQUE_LIMIT_NM, color="red", lw=0.8, ls=":")
        _mark_events(ax, metrics, scenario)
        ax.set_ylabel(f"{leg} [Nm]")
        ax.legend(loc="upper right", fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"Applied joint torques (limit +-{TORQUE_LIMIT_NM} Nm dotted)")
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "torques.png")


def write_plots(
    rec: Recording, metrics: dict[str, Any], out: Path, scenario: Scenario | None = None
) -> list[Path]:
    """The five PNGs of the report in ``out``; returns their paths."""
    return [
        f(rec, metrics, out, scenario)
        for f in (plot_velocity, plot_gait, plot_forces, plot_estimator, plot_torques)
    ]


# =========================================================================== HTML
def _cell(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    if isinstance(x, dict):
        return ", ".join(f"{k} {_cell(v)}" for k, v in x.items())
    if isinstance(x, list):
        return "[" + ", ".join(_cell(v) for v in x) + "]"
    return html.escape(str(x))


def _table(rows: list[dict[str, Any]], columns: list[str]) -> str:
    if not rows:
        return "<p>none</p>"
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(r.get(c))}</td>" for c in columns) + "</tr>" for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


_COMPARISON_FIELDS = {
    "kind": "kind",
    "duration [s]": "duration_s",
    "peak alpha": "peak_angular_acceleration",
    "rms alpha": "rms_angular_acceleration",
    "peak dtau": "peak_torque_jump_nm",
}
_COMPARISON_COLUMNS = ("t_start", "change", "window") + tuple(
    f"{side}: {label}" for side in ("this", "other") for label in _COMPARISON_FIELDS
)


def _comparison_rows(comparison: dict[str, Any]) -> list[dict[str, Any]]:
    """``transition_comparison`` rows flattened into the HTML table's columns."""
    rows = []
    for row in comparison["rows"]:
        this = row["this"]
        flat = {
            "t_start": this["t_start"],
            "change": f"beta {this['duty_before']:.2f} -> {this['duty_after']:.2f}",
            "window": row["window"],
        }
        for side in ("this", "other"):
            for label, key in _COMPARISON_FIELDS.items():
                flat[f"{side}: {label}"] = row[side][key]
        rows.append(flat)
    return rows


def write_html(metrics: dict[str, Any], plots: list[Path], out: Path) -> Path:
    """``out/report.html``: summary and metric tables, the plots, the video and frame."""
    fall = metrics["fall"]
    general = [
        {"metric": "bag", "value": metrics.get("bag")},
        {"metric": "duration [s]", "value": metrics["duration_s"]},
        {"metric": "fell", "value": fall["fell"]},
        {"metric": "fall time [s]", "value": fall["fall_time_s"]},
        {"metric": "min base height [m]", "value": fall["min_base_height_m"]},
        {"metric": "max tilt [rad]", "value": fall["max_tilt_rad"]},
    ]
    est = metrics.get("estimator") or {}
    general += [
        {"metric": "estimator velocity RMSE [m/s]", "value": est.get("velocity_rmse_mps")},
        {"metric": "estimator height RMSE [m]", "value": est.get("height_rmse_m")},
    ]
    swing = metrics.get("swing_tracking") or {}
    general += [
        {"metric": "swing feet vs reference, mid-swing: RMS [m]", "value": swing.get("rms_m")},
        {"metric": "swing feet vs reference, mid-swing: p95 [m]", "value": swing.get("p95_m")},
    ]
    tq = metrics["torques"]
    if tq.get("samples"):
        general.append({"metric": "max |tau| per joint [Nm]", "value": tq["max_abs_nm"]})
        general.append({"metric": "fraction at limit", "value": tq["fraction_at_limit"]})
    for source, stats in metrics.get("forces", {}).items():
        for key, value in stats.items():
            general.append({"metric": f"forces {source} {key}", "value": value})
    if metrics.get("real_time"):
        general.append({"metric": "real-time factor", "value": metrics["real_time"]})
    video = metrics.get("video", {})
    general.append({"metric": "video", "value": f"{video.get('status')}: {video.get('message')}"})

    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>solo-report</title>",
        "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;"
        "font-size:13px;margin-bottom:1.5em}td,th{border:1px solid #bbb;padding:3px 6px}"
        "img{max-width:100%}</style></head><body>",
        f"<h1>Solo-12 run report: {html.escape(str(metrics.get('bag', '')))}</h1>",
        "<h2>Summary</h2>",
        _table(general, ["metric", "value"]),
        "<h2>Velocity tracking (heading frame, after the transient)</h2>",
        _table(
            metrics["velocity_tracking"],
            [
                "t_start",
                "t_end",
                "cmd_vx",
                "cmd_vy",
                "cmd_wz",
                "vx",
                "vy",
                "wz",
                "linear_relative_error",
                "yaw_rate_relative_error",
            ],
        ),
        "<h2>Duty factor per gait window</h2>",
        _table(
            metrics["duty_factor"],
            [
                "t_start",
                "t_end",
                "planned_duty_factor",
                "phase_offsets",
                "planned_stance_fraction",
                "measured_duty_factor",
            ],
        ),
        "<h2>Gait transitions</h2>",
        _table(
            metrics["gait_transitions"],
            [
                "t_start",
                "duty_before",
                "duty_after",
                "peak_angular_acceleration",
                "steady_peak_angular_acceleration",
                "peak_torque_jump_nm",
                "steady_peak_torque_jump_nm",
            ],
        ),
    ]
    comparison = metrics.get("transition_comparison")
    if comparison:
        parts.append(
            f"<h2>Gait transitions against {html.escape(str(comparison['other_bag']))}</h2>"
            "<p>Each pair measured over one shared window (peak and RMS base angular "
            "acceleration in rad/s², peak per-tick torque jump in Nm).</p>"
        )
        parts.append(_table(_comparison_rows(comparison), list(_COMPARISON_COLUMNS)))
    if video.get("status") == "ok":
        parts.append("<h2>Video</h2>")
        parts.append(
            f"<video controls width='640' src='{html.escape(Path(video['path']).name)}'></video>"
        )
    if (out / "frame.png").exists():
        parts.append("<p><img src='frame.png' width='480'></p>")
    parts.append("<h2>Plots</h2>")
    for p in plots:
        parts.append(f"<p><img src='{html.escape(p.name)}'></p>")
    parts.append("</body></html>")
    path = out / "report.html"
    path.write_text("\n".join(parts))
    return path


# =========================================================================== video
def video_configurations(rec: Recording, fps: float, seconds: float | None) -> tuple:
    """Frame times (F,) [s] and pinocchio configurations (F, 19) [x y z qx qy qz qw, 12 q].

    The base pose comes from the ground truth, the joints from ``joint_states`` (each the
    latest sample at or before the frame time).
    """
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps}")
    t_end = rec.t_end if seconds is None else min(rec.t_end, rec.t_start + seconds)
    times = np.arange(rec.t_start, t_end + 1e-9, 1.0 / fps)
    if len(rec.joint_t) == 0:
        raise ValueError("rec: no joint_states to pose the robot")
    i = np.clip(np.searchsorted(rec.truth_t, times, side="right") - 1, 0, len(rec.truth_t) - 1)
    j = np.clip(np.searchsorted(rec.joint_t, times, side="right") - 1, 0, len(rec.joint_t) - 1)
    quat = rec.truth_quaternion[i]
    quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q = np.concatenate([rec.truth_position[i], quat, rec.joint_q[j]], axis=1)
    return times, q


def render_video(
    rec: Recording, out: Path, fps: float = 30.0, seconds: float | None = None
) -> dict[str, Any]:
    """Render ``out/video.mp4`` and ``out/frame.png`` in a child process; never raises.

    Returns ``{"status": "ok" | "unavailable" | "error", "message", ...}``; with "ok" also
    ``path``, ``frames``, ``render_fps`` (frames per wall second) and ``backend``.
    """
    try:
        times, q = video_configurations(rec, fps, seconds)
    except ValueError as exc:
        return {"status": "error", "message": str(exc)}
    env_gl = os.environ.get("MUJOCO_GL")
    backends = (env_gl,) if env_gl else GL_BACKENDS
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        frames_file = Path(tmp) / "frames.npz"
        np.savez(frames_file, times=times, q=q)
        timeout = RENDER_TIMEOUT_BASE_S + RENDER_TIMEOUT_PER_FRAME_S * len(times)
        for backend in backends:
            cmd = [
                sys.executable,
                "-m",
                "solo_sim_bridge.report_plots",
                "render",
                str(frames_file),
                str(out),
                "--fps",
                str(fps),
            ]
            env = dict(os.environ, MUJOCO_GL=backend)
            if backend == "osmesa":
                env.setdefault("PYOPENGL_PLATFORM", "osmesa")
            elif backend == "egl":
                env.setdefault("PYOPENGL_PLATFORM", "egl")
            try:
                # stderr is inherited: the child's progress bar and errors show up live.
                done = subprocess.run(
                    cmd,
                    env=env,
                    stdout=subprocess.PIPE,
                    text=True,
                    timeout=timeout,
                    check=False,
                )
            except (OSError, subprocess.TimeoutExpired) as exc:
                failures.append(f"{backend}: {exc}")
                continue
            lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
            result = json.loads(lines[-1]) if lines else {}
            if done.returncode == 0 and result.get("status") == "ok":
                result["backend"] = backend
                return result
            reason = result.get("message", "no result")[-STDERR_TAIL_CHARS:]
            failures.append(f"{backend}: exit {done.returncode}: {reason}")
    return {
        "status": "unavailable",
        "message": "offscreen rendering impossible here (" + " | ".join(failures) + ")",
    }


def render_frames(frames_file: Path, out: Path, fps: float) -> dict[str, Any]:
    """The child's work: pose the model at each configuration, render, encode (MP4 + PNG)."""
    import imageio.v2 as imageio
    import mujoco

    from solo_sim_bridge.mjcf import TRACKING_CAMERA
    from solo_sim_bridge.sim import SoloSim

    data = np.load(frames_file)
    times, q = data["times"], data["q"]
    sim = SoloSim()
    width, height = VIDEO_SIZE
    renderer = mujoco.Renderer(sim.model, height=height, width=width)
    # Shadows and reflections roughly halve the frame rate and add nothing to a report video.
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    video_path = out / "video.mp4"
    middle = len(times) // 2
    bar = ProgressBar("rendering")
    start = time.monotonic()
    writer = imageio.get_writer(
        video_path, fps=fps, codec="libx264", quality=7, macro_block_size=16
    )
    try:
        for k in range(len(times)):
            sim.set_pinocchio_state(q[k])
            renderer.update_scene(sim.data, camera=TRACKING_CAMERA)
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
            renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
            pixels = renderer.render()
            writer.append_data(pixels)
            if k == middle:
                imageio.imwrite(out / "frame.png", pixels)
            bar.update((k + 1) / len(times))
    finally:
        writer.close()
        renderer.close()
    bar.close()
    wall = time.monotonic() - start
    return {
        "status": "ok",
        "message": f"{len(times)} frames of {times[-1] - times[0]:.2f} s sim time",
        "path": str(video_path),
        "frame": str(out / "frame.png"),
        "frames": len(times),
        "fps": fps,
        "render_fps": len(times) / wall if wall > 0 else None,
        "render_wall_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    """Child entry: ``python -m solo_sim_bridge.report_plots render FRAMES.npz OUTDIR``."""
    parser = argparse.ArgumentParser(prog="python -m solo_sim_bridge.report_plots")
    sub = parser.add_subparsers(dest="command", required=True)
    render = sub.add_parser("render", help="render frames (npz of times, q) to OUTDIR/video.mp4")
    render.add_argument("frames", type=Path)
    render.add_argument("out", type=Path)
    render.add_argument("--fps", type=float, default=30.0)
    args = parser.parse_args(argv)
    try:
        result = render_frames(args.frames, args.out, args.fps)
    except Exception as exc:  # noqa: BLE001 - any GL/codec failure is reported to the parent
        print(json.dumps({"status": "error", "message": f"{type(exc).__name__}: {exc}"}))
        return 1
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
