"""solo-cmd: validation, steps parsing and teleop keys without ROS, then real runs over DDS.

The DDS tests run ``python -m solo_sim_bridge.cmd`` in a child process (same domain as the
fixture's context, inherited through the environment) while a :class:`Receiver` node spins here
and keeps every ``cmd_vel`` message with its arrival time. Timing bounds are loose: the machine
is shared.
"""

from __future__ import annotations

import math
import os
import pty
import signal
import subprocess
import sys
import termios
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import Twist
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from solo_msgs_py import convert, topics
from solo_msgs_py.convert import MAX_COMMAND, VelocityCommand
from solo_msgs_py.qos import CLOCK_QOS, COMMAND_QOS
from solo_sim_bridge.cmd import (
    ZERO,
    CommandError,
    Step,
    apply_key,
    check_command,
    command_at,
    keys_of,
    main,
    next_change,
    parse_options,
    parse_step,
    parse_steps,
    parse_steps_file,
)

CMD = [sys.executable, "-m", "solo_sim_bridge.cmd"]
CHILD_TIMEOUT_S = 20.0  # s wall: longest any child run may take before the test fails
V = VelocityCommand


# ----------------------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("values", "match"),
    [
        ((2.5, 0.0, 0.0), r"^vx: 2\.5 is beyond the limit of ±2 m/s"),
        ((-2.01, 0.0, 0.0), r"^vx: -2\.01 is beyond"),
        ((0.0, 1.5, 0.0), r"^vy: 1\.5 is beyond the limit of ±1 m/s"),
        ((0.0, 0.0, -3.5), r"^wz: -3\.5 is beyond the limit of ±3 rad/s"),
        ((math.nan, 0.0, 0.0), r"^vx: must be finite, got nan"),
        ((0.0, math.inf, 0.0), r"^vy: must be finite"),
        ((0.0, 0.0, -math.inf), r"^wz: must be finite"),
        ((0.0, "fast", 0.0), r"^vy: expected a number"),
        ((True, 0.0, 0.0), r"^vx: expected a number"),
    ],
)
def test_check_command_names_the_field(values: tuple, match: str) -> None:
    with pytest.raises(CommandError, match=match):
        check_command(*values)


def test_check_command_accepts_the_limits_exactly() -> None:
    assert check_command(*MAX_COMMAND) == MAX_COMMAND
    assert check_command(-MAX_COMMAND.vx, -MAX_COMMAND.vy, -MAX_COMMAND.wz) == V(-2.0, -1.0, -3.0)


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["const", "--vx", "2.5"], ["argument --vx", "vx: 2.5 is beyond"]),
        (["const", "--vy", "nan"], ["argument --vy", "vy: must be finite"]),
        (["const", "--wz=-inf"], ["argument --wz", "wz: must be finite"]),
        (["const", "--vx", "fast"], ["argument --vx", "not a number"]),
        (["const", "--rate", "0"], ["argument --rate", "> 0"]),
        (["const", "--rate", "5000"], ["argument --rate", "<= 1000"]),
        (["const", "--duration", "-1"], ["argument --duration"]),
        (["const", "--wait-timeout", "nan"], ["argument --wait-timeout"]),
        (["steps", "--step", "0:0.1:0"], ["argument --step", "t:vx:vy:wz"]),
        (["steps", "--step", "0:0.1:0:9"], ["argument --step", "wz: 9 is beyond"]),
        (["steps", "--step=-1:0:0:0"], ["argument --step", "t: must be a finite time"]),
        (["steps", "--step", "0:x:0:0"], ["argument --step", "vx: not a number"]),
        (["walk"], ["invalid choice"]),
        ([], ["MODE"]),
    ],
)
def test_bad_arguments_exit_2_naming_the_option(
    argv: list[str], fragments: list[str], capsys: pytest.CaptureFixture
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        parse_options(argv)
    assert exit_info.value.code == 2
    last_line = capsys.readouterr().err.strip().splitlines()[-1]
    for fragment in fragments:
        assert fragment in last_line


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["steps"], "give FILE.yaml or at least one --step"),
        (["steps", "plan.yaml", "--step", "0:0:0:0"], "not both"),
        (["steps", "--step", "1:0:0:0", "--step", "0.5:0:0:0"], r"--step\[1\]\.t: 0\.5 s comes"),
        (["steps", "--step", "2:0.1:0:0", "--duration", "1"], "--duration: 1 s ends before"),
        (["steps", "missing.yaml"], "cannot read steps file missing.yaml"),
    ],
)
def test_bad_step_sequences_are_command_errors(
    argv: list[str], match: str, capsys: pytest.CaptureFixture
) -> None:
    with pytest.raises(CommandError, match=match):
        parse_options(argv)
    # main reports the same in one line and exits 2, before touching ROS.
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("solo-cmd: error: ")


def test_subprocess_errors_exit_2_with_one_clear_line(tmp_path: Path) -> None:
    plan = tmp_path / "plan.yaml"
    plan.write_text("steps:\n  - {t: 0.0, vx: 0.2}\n  - {t: 1.0, vy: 1.7}\n")
    runs = {
        "vx": subprocess.Popen([*CMD, "const", "--vx", "3"], stderr=subprocess.PIPE, text=True),
        "file": subprocess.Popen([*CMD, "steps", str(plan)], stderr=subprocess.PIPE, text=True),
        "tty": subprocess.Popen(
            [*CMD, "teleop"], stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
        ),
    }
    runs["domain"] = subprocess.Popen(
        [*CMD, "const", "--vx", "0.1"],
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "ROS_DOMAIN_ID": "robot"},
    )
    errors = {}
    for name, proc in runs.items():
        _, errors[name] = proc.communicate(timeout=CHILD_TIMEOUT_S)
        assert proc.returncode == 2, (name, errors[name])
        assert "Traceback" not in errors[name]
    assert errors["vx"].strip().splitlines()[-1] == (
        "solo-cmd const: error: argument --vx: vx: 3 is beyond the limit of ±2 m/s"
    )
    assert errors["file"].strip() == (
        f"solo-cmd: error: {plan}: steps[1].vy: 1.7 is beyond the limit of ±1 m/s"
    )
    assert errors["tty"].strip().startswith("solo-cmd: error: teleop needs an interactive")
    assert "not a TTY" in errors["tty"]
    assert errors["domain"].strip() == (
        "solo-cmd: error: ROS_DOMAIN_ID must be an integer in [0, 232], got 'robot'"
    )


def test_help_lists_examples_and_limits() -> None:
    run = subprocess.run([*CMD, "--help"], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0
    assert "examples:" in run.stdout and "--ros-args -r cmd_vel:=" in run.stdout
    assert "|vx| <= 2 m/s" in run.stdout


# ----------------------------------------------------------------------------- steps
@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("0:0.3:0:0", Step(0.0, V(0.3, 0.0, 0.0))),
        ("2.5:-0.2:0.1:-0.5", Step(2.5, V(-0.2, 0.1, -0.5))),
        ("1e-1:2:1:3", Step(0.1, V(2.0, 1.0, 3.0))),
    ],
)
def test_parse_step(text: str, expected: Step) -> None:
    assert parse_step(text) == expected


def test_parse_steps_list_holds_left_out_axes() -> None:
    plan = parse_steps(
        [{"t": 0, "vx": 0.3}, {"t": 1.5, "wz": 0.5}, {"t": 3, "vx": 0.0, "vy": -0.1}]
    )
    assert plan.duration_s is None
    assert plan.steps == (
        Step(0.0, V(0.3, 0.0, 0.0)),
        Step(1.5, V(0.3, 0.0, 0.5)),
        Step(3.0, V(0.0, -0.1, 0.5)),
    )


def test_parse_steps_file_mapping_with_duration(tmp_path: Path) -> None:
    path = tmp_path / "plan.yaml"
    path.write_text(
        "steps:\n"
        "  - {t: 0.0, vx: 0.3}\n"
        "  - {t: 2.0, wz: 0.5}\n"
        "  - {t: 4.0, vx: 0.0, wz: 0.0}\n"
        "duration: 5.0\n"
    )
    plan = parse_steps_file(path)
    assert plan.duration_s == 5.0
    assert [s.t for s in plan.steps] == [0.0, 2.0, 4.0]
    assert plan.steps[1].command == V(0.3, 0.0, 0.5)
    assert plan.steps[2].command == ZERO
    options = parse_options(["steps", str(path), "--duration", "4.5", "--sim-time"])
    assert options.duration_s == 4.5 and options.sim_time and options.steps == plan.steps


def test_parse_steps_accepts_a_scenario_file() -> None:
    scenario = yaml.safe_load(
        "duration: 6.0\ngait: trot\n"
        "commands:\n  - {t: 0.0, vx: 0.0}\n  - {t: 1.0, vx: 0.5}\n  - {t: 3.0, wz: 0.2}\n"
    )
    plan = parse_steps(scenario, "walk.yaml")
    assert plan.duration_s == 6.0
    assert plan.steps == (
        Step(0.0, ZERO),
        Step(1.0, V(0.5, 0.0, 0.0)),
        Step(3.0, V(0.5, 0.0, 0.2)),
    )


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ([], r"f\.yaml: steps: expected a non-empty list"),
        ({"steps": [{"t": 0}], "speed": 1}, r"f\.yaml: speed: unknown key"),
        ({"duration": 2.0}, r"f\.yaml: steps: missing"),
        ([{"t": 0, "vz": 0.1}], r"steps\[0\]\.vz: unknown key"),
        ([{"vx": 0.1}], r"steps\[0\]\.t: missing"),
        ([{"t": 0}, {"t": -1}], r"steps\[1\]\.t: must be a finite time >= 0"),
        ([{"t": 0}, {"t": math.nan}], r"steps\[1\]\.t: must be a finite time"),
        ([{"t": 2}, {"t": 1}], r"steps\[1\]\.t: 1 s comes before the previous 2 s"),
        ([{"t": 0}, {"t": 1, "vx": 2.2}], r"steps\[1\]\.vx: 2\.2 is beyond"),
        ([{"t": 0, "wz": ".5"}], r"steps\[0\]\.wz: expected a number"),
        ([3.0], r"steps\[0\]: expected a mapping"),
        ({"steps": [{"t": 0}, {"t": 3}], "duration": 2}, r"duration: 2 s ends before"),
        ({"duration": 5, "commands": [{"t": 0, "vy": 3}]}, r"commands\[0\]\.vy"),
    ],
)
def test_parse_steps_errors_name_the_key(data: object, match: str) -> None:
    with pytest.raises(CommandError, match=match):
        parse_steps(data, "f.yaml")


def test_parse_steps_file_not_yaml(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("steps: [\n")
    with pytest.raises(CommandError, match="bad.yaml: not valid YAML"):
        parse_steps_file(path)


def test_command_at_holds_each_step_until_the_next() -> None:
    steps = (Step(0.5, V(0.1, 0, 0)), Step(1.0, V(0.2, 0, 0)), Step(1.0, V(0.3, 0, 0)))
    assert command_at(steps, 0.0) == ZERO  # before the first step
    assert command_at(steps, 0.5) == V(0.1, 0, 0)
    assert command_at(steps, 0.99) == V(0.1, 0, 0)
    assert command_at(steps, 1.0) == V(0.3, 0, 0)  # two steps at one time: the later wins
    assert command_at(steps, 100.0) == V(0.3, 0, 0)
    assert next_change(steps, 0.0) == 0.5
    assert next_change(steps, 0.5) == 1.0
    assert next_change(steps, 1.0) is None


# ----------------------------------------------------------------------------- teleop keys
@pytest.mark.parametrize(
    ("key", "expected"),
    [
        ("w", V(0.35, 0.1, -0.2)),
        ("s", V(0.25, 0.1, -0.2)),
        ("a", V(0.3, 0.15, -0.2)),
        ("d", V(0.3, 0.05, -0.2)),
        ("q", V(0.3, 0.1, -0.1)),
        ("e", V(0.3, 0.1, -0.3)),
        ("W", V(0.35, 0.1, -0.2)),
        (" ", ZERO),
        ("z", V(0.3, 0.1, -0.2)),
        ("\r", V(0.3, 0.1, -0.2)),
    ],
)
def test_apply_key_changes_one_axis(key: str, expected: VelocityCommand) -> None:
    outcome = apply_key(V(0.3, 0.1, -0.2), key)
    assert not outcome.quit
    assert outcome.command == expected  # exact: increments are rounded, no float drift


@pytest.mark.parametrize("key", ["x", "X", "\x03"])
def test_apply_key_quit_keys_stop(key: str) -> None:
    assert apply_key(V(0.3, 0.1, -0.2), key) == (ZERO, True)


def test_apply_key_repeated_presses_are_exact_and_clamped() -> None:
    command = ZERO
    for _ in range(6):
        command = apply_key(command, "w").command
    assert command.vx == 0.3
    for _ in range(6):
        command = apply_key(command, "s").command
    assert command == ZERO and math.copysign(1.0, command.vx) == 1.0
    for key, axis in (("w", "vx"), ("s", "vx"), ("a", "vy"), ("d", "vy"), ("q", "wz")):
        for _ in range(100):
            command = apply_key(command, key).command
        limit = getattr(MAX_COMMAND, axis)
        assert abs(getattr(command, axis)) == limit
    limits = V(0.1, 0.1, 0.15)
    assert apply_key(V(0.1, 0, 0.15), "w", limits).command == V(0.1, 0, 0.15)
    assert apply_key(V(0.1, 0, 0.15), "q", limits).command == V(0.1, 0, 0.15)


def test_keys_of_drops_escape_sequences() -> None:
    assert keys_of(b"w\x1b[Aa\x1bOBq\x1b[1;5Cx") == ["w", "a", "q", "x"]
    assert keys_of(b" \x03") == [" ", "\x03"]


# ----------------------------------------------------------------------------- over DDS
class Receiver(Node):
    """Keeps every ``cmd_vel`` message as (arrival monotonic s, VelocityCommand)."""

    def __init__(self, context: Context, topic: str = topics.CMD_VEL.name) -> None:
        super().__init__("cmd_receiver", context=context)
        self.received: list[tuple[float, VelocityCommand]] = []
        self.create_subscription(Twist, topic, self._on_twist, COMMAND_QOS)

    def _on_twist(self, msg: Twist) -> None:
        self.received.append((time.monotonic(), convert.twist_from_msg(msg)))

    @property
    def commands(self) -> list[VelocityCommand]:
        return [c for _, c in self.received]

    def ends_with_zero(self) -> bool:
        return bool(self.received) and self.received[-1][1] == ZERO

    def changes(self) -> list[tuple[float, VelocityCommand]]:
        """The first arrival of each new command, in order."""
        out: list[tuple[float, VelocityCommand]] = []
        for t, c in self.received:
            if not out or out[-1][1] != c:
                out.append((t, c))
        return out


def _run_child(
    context: Context,
    spin_until: Callable,
    receiver: Receiver,
    args: list[str],
    *,
    extra_nodes: tuple[Node, ...] = (),
    while_running: Callable[[subprocess.Popen], None] | None = None,
) -> subprocess.CompletedProcess:
    """Run solo-cmd ``args`` in a child while ``receiver`` (and ``extra_nodes``) spin here.

    ``while_running(proc)`` is called on every spin step (to send a signal, for instance).
    """
    executor = EventsExecutor(context=context)
    for node in (receiver, *extra_nodes):
        executor.add_node(node)
    proc = subprocess.Popen(
        [*CMD, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )

    def done() -> bool:
        if while_running is not None and proc.poll() is None:
            while_running(proc)
        return proc.poll() is not None and receiver.ends_with_zero()

    try:
        spin_until(executor, done, CHILD_TIMEOUT_S)
        out, err = proc.communicate(timeout=CHILD_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def test_const_half_a_second_then_zero(ros_context: Context, ros_spin_until) -> None:
    receiver = Receiver(ros_context)
    args = ["const", "--vx", "0.3", "--vy", "-0.1", "--wz", "0.2", "--duration", "0.5"]
    try:
        run = _run_child(ros_context, ros_spin_until, receiver, [*args, "--rate", "20"])
    finally:
        receiver.destroy_node()
    assert run.returncode == 0, run.stderr
    assert "done: sent" in run.stdout
    commands = receiver.commands
    assert commands[-1] == ZERO
    assert set(commands[:-1]) == {V(0.3, -0.1, 0.2)}
    assert 7 <= len(commands) - 1 <= 13, len(commands)  # 0.5 s at 20 Hz: ~10
    span = receiver.received[-1][0] - receiver.received[0][0]
    assert 0.35 < span < 1.0, span


def test_steps_come_in_order_on_time(ros_context: Context, ros_spin_until) -> None:
    receiver = Receiver(ros_context)
    steps = ["--step", "0:0.1:0:0", "--step", "0.3:0.2:0:0", "--step", "0.6:0:0.05:-0.5"]
    try:
        run = _run_child(
            ros_context,
            ros_spin_until,
            receiver,
            ["steps", *steps, "--duration", "0.9", "--rate", "50"],
        )
    finally:
        receiver.destroy_node()
    assert run.returncode == 0, run.stderr
    changes = receiver.changes()
    assert [c for _, c in changes] == [V(0.1, 0, 0), V(0.2, 0, 0), V(0, 0.05, -0.5), ZERO]
    t0 = changes[0][0]
    offsets = [t - t0 for t, _ in changes]
    assert offsets[1] == pytest.approx(0.3, abs=0.1), offsets
    assert offsets[2] == pytest.approx(0.6, abs=0.1), offsets
    assert offsets[3] == pytest.approx(0.9, abs=0.15), offsets
    # Each set point is re-sent at ~50 Hz while it holds (0.3 s: ~15 messages).
    counts = [receiver.commands.count(c) for _, c in changes[:3]]
    assert all(8 <= n <= 22 for n in counts), counts


class FastClock(Node):
    """Publishes ``clock`` at 100 Hz wall, sim time running ``SPEED`` times faster from 100 s."""

    SPEED = 4.0  # sim s per wall s
    PERIOD_S = 0.01  # s wall
    START_NS = 100 * convert.NS_PER_S  # ns sim time: not 0, so "since start" is tested

    def __init__(self, context: Context) -> None:
        super().__init__("fast_clock", context=context)
        self._publisher = self.create_publisher(convert.Clock, topics.CLOCK.name, CLOCK_QOS)
        self._now_ns = self.START_NS
        self.create_timer(self.PERIOD_S, self._tick)

    def _tick(self) -> None:
        self._publisher.publish(convert.clock_to_msg(self._now_ns))
        self._now_ns += int(self.SPEED * self.PERIOD_S * convert.NS_PER_S)


def test_steps_with_sim_time_follow_the_clock(ros_context: Context, ros_spin_until) -> None:
    receiver = Receiver(ros_context)
    clock = FastClock(ros_context)
    steps = ["--step", "0:0.1:0:0", "--step", "2:0.2:0:0"]
    try:
        run = _run_child(
            ros_context,
            ros_spin_until,
            receiver,
            ["steps", *steps, "--duration", "3", "--sim-time"],
            extra_nodes=(clock,),
        )
    finally:
        clock.destroy_node()
        receiver.destroy_node()
    assert run.returncode == 0, run.stderr
    changes = receiver.changes()
    assert [c for _, c in changes] == [V(0.1, 0, 0), V(0.2, 0, 0), ZERO]
    # 2 s and 3 s of sim time at 4x: 0.5 s and 0.75 s of wall time (wall timing would be 2 s
    # and 3 s). The first set point may reach us late (its first sends can precede the match:
    # measured 0.35 s on a slow machine), which only shortens the first offset; the step from
    # the second set point to the last (1 s of sim time) is what the clock alone decides.
    offsets = [t - changes[0][0] for t, _ in changes]
    assert offsets[1] <= 2.0 / FastClock.SPEED + 0.15, offsets
    assert offsets[2] - offsets[1] == pytest.approx(1.0 / FastClock.SPEED, abs=0.1), offsets


def test_sim_time_without_clock_exits_1(ros_context: Context) -> None:
    run = subprocess.run(
        [*CMD, "steps", "--step", "0:0.1:0:0", "--sim-time", "--wait-timeout", "0.3"],
        capture_output=True,
        text=True,
        timeout=CHILD_TIMEOUT_S,
    )
    assert run.returncode == 1, run.stderr
    assert "error: no message on /clock within 0.3 s" in run.stderr
    assert "Traceback" not in run.stderr


def test_const_until_sigint_on_a_remapped_topic(ros_context: Context, ros_spin_until) -> None:
    receiver = Receiver(ros_context, "/robot/cmd_vel")
    interrupted = []

    def interrupt_after_a_few(proc: subprocess.Popen) -> None:
        if not interrupted and len(receiver.received) >= 5:
            proc.send_signal(signal.SIGINT)
            interrupted.append(len(receiver.received))

    args = ["const", "--vx", "0.2", "--ros-args", "-r", "cmd_vel:=/robot/cmd_vel"]
    try:
        run = _run_child(
            ros_context, ros_spin_until, receiver, args, while_running=interrupt_after_a_few
        )
    finally:
        receiver.destroy_node()
    assert interrupted, "no command arrived on the remapped topic"
    assert run.returncode == 130, run.stderr
    assert "interrupted: sent" in run.stdout and "/robot/cmd_vel" in run.stdout
    assert receiver.commands[-1] == ZERO
    assert set(receiver.commands[:-1]) == {V(0.2, 0.0, 0.0)}


def test_teleop_in_a_pty(ros_context: Context, ros_spin_until) -> None:
    """Keys typed into a pseudo-terminal become commands; the terminal is restored at the end."""
    receiver = Receiver(ros_context)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(receiver)
    master, slave = pty.openpty()
    attributes_before = termios.tcgetattr(slave)
    screen = bytearray()

    def drain() -> None:  # the child's status line must not fill the pty buffer
        while True:
            try:
                data = os.read(master, 1024)
            except OSError:  # EIO: the child closed its side
                return
            if not data:
                return
            screen.extend(data)

    proc = subprocess.Popen(
        [*CMD, "teleop", "--rate", "20"], stdin=slave, stdout=slave, stderr=subprocess.PIPE
    )
    reader = threading.Thread(target=drain, daemon=True)
    reader.start()

    def type_and_expect(keys: bytes, expected: VelocityCommand) -> None:
        os.write(master, keys)
        got = ros_spin_until(
            executor, lambda: bool(receiver.received) and receiver.commands[-1] == expected, 5.0
        )
        assert got, (keys, receiver.commands[-3:])

    try:
        assert ros_spin_until(executor, lambda: bool(receiver.received), CHILD_TIMEOUT_S)
        assert receiver.commands[0] == ZERO
        type_and_expect(b"www", V(0.15, 0.0, 0.0))
        type_and_expect(b"aq", V(0.15, 0.05, 0.1))
        type_and_expect(b"ee\x1b[D", V(0.15, 0.05, -0.1))  # the arrow key is ignored
        type_and_expect(b" ", ZERO)
        type_and_expect(b"s", V(-0.05, 0.0, 0.0))
        n_before_quit = len(receiver.received)
        os.write(master, b"\x03")  # Ctrl-C arrives as a byte in raw mode: quit
        _, err = proc.communicate(timeout=CHILD_TIMEOUT_S)
        ros_spin_until(executor, receiver.ends_with_zero, 2.0)
        attributes_after = termios.tcgetattr(slave)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        receiver.destroy_node()
        os.close(slave)
        reader.join(timeout=2.0)
        os.close(master)
    assert proc.returncode == 0, err
    assert receiver.commands[-1] == ZERO and len(receiver.received) > n_before_quit
    assert attributes_after == attributes_before  # raw mode undone
    assert b"vx -0.05 m/s  vy +0.00 m/s  wz +0.00 rad/s" in bytes(screen)
    assert b"quit: sent" in bytes(screen)
