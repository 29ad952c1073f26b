"""``solo-cmd``: drive the robot from the command line, publishing ``cmd_vel`` to a running graph.

Three modes, all publishing ``geometry_msgs/Twist`` on the relative topic ``cmd_vel`` (so
``--ros-args -r cmd_vel:=/other`` and namespaces work) with :data:`COMMAND_QOS`:

- ``const``: one command at ``--rate`` Hz for ``--duration`` s of wall time (default: until Ctrl-C);
- ``steps``: timed set points ``(t, vx, vy, wz)`` held until the next one, from ``--step`` options
  or a YAML file; ``--sim-time`` times them by the graph's ``/clock`` instead of the wall clock;
- ``teleop``: keyboard teleop in the terminal (raw mode, restored on exit).

Every value is checked against :data:`solo_msgs_py.convert.MAX_COMMAND` before anything starts
(exit 2 naming the field). Before the first command the tool waits, bounded by
``--wait-timeout``, for a subscriber; on every exit (duration over, quit key, Ctrl-C, SIGTERM,
error) it sends one zero command and waits briefly for reliable readers to acknowledge it.

Layers, so the parsing and the timing are testable without ROS: :func:`parse_step`,
:func:`parse_steps_file`, :func:`command_at` and :func:`apply_key` are pure;
:class:`CmdNode` holds the publisher (and the ``/clock`` subscription of ``--sim-time``);
:func:`run_profile` and :func:`run_teleop` are the publishing loops.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import select
import signal
import sys
import termios
import threading
import time
import tty
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple, TextIO

import rclpy
import yaml
from geometry_msgs.msg import Twist
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from rosgraph_msgs.msg import Clock

from solo_msgs_py import topics
from solo_msgs_py.convert import MAX_COMMAND, VelocityCommand, stamp_ns_of, twist_to_msg
from solo_msgs_py.local_dds import configure_local_dds
from solo_msgs_py.qos import COMMAND_QOS, MONITOR_QOS, offered
from solo_msgs_py.spinning import SPIN_TIMEOUT_S, make_executor

PROG = "solo-cmd"
CMD_NODE = "solo_cmd"
EXIT_OK = 0
EXIT_ERROR = 1  # a runtime failure: no /clock with --sim-time, the clock stopped
EXIT_USAGE = 2  # bad arguments or an unreadable steps file (argparse uses 2 as well)
EXIT_INTERRUPTED = 130  # Ctrl-C / SIGTERM, the shell convention 128 + SIGINT
NS_PER_S = 1_000_000_000  # ns per s
DEFAULT_RATE_HZ = 20.0  # Hz wall: how often the current command is re-sent
MAX_RATE_HZ = 1000.0  # Hz: beyond this a rate is a typo
DEFAULT_WAIT_TIMEOUT_S = 5.0  # s wall: longest wait for a subscriber (and the first /clock)
SUBSCRIBER_POLL_S = 0.05  # s wall between two checks of the subscription count
ACK_TIMEOUT_S = 1.0  # s wall: longest wait at exit for readers to acknowledge the zero command
ZERO = VelocityCommand(0.0, 0.0, 0.0)
AXES = ("vx", "vy", "wz")
UNITS = {"vx": "m/s", "vy": "m/s", "wz": "rad/s"}

# Teleop: one key press changes one axis by one increment (units as in UNITS).
TELEOP_INCREMENTS = {
    "w": ("vx", +0.05),  # m/s forward
    "s": ("vx", -0.05),  # m/s backward
    "a": ("vy", +0.05),  # m/s to the left (y is left in base_link)
    "d": ("vy", -0.05),  # m/s to the right
    "q": ("wz", +0.1),  # rad/s counter-clockwise (turn left)
    "e": ("wz", -0.1),  # rad/s clockwise (turn right)
}
TELEOP_STOP_KEYS = (" ",)
TELEOP_QUIT_KEYS = ("x", "\x03")  # x, Ctrl-C (raw mode delivers it as a byte, not SIGINT)
TELEOP_DECIMALS = 6  # rounding after each increment, so 0.05 steps do not accumulate 1e-17 noise
TELEOP_READ_BYTES = 64  # bytes read from the terminal at once
TELEOP_HELP = "w/s vx  a/d vy  q/e wz  space stop  x quit"
# Terminal escape sequences (arrow keys, function keys) are dropped whole, so that the final
# letter of "ESC [ A" is not taken for a key.
_ESCAPE_SEQUENCE = re.compile(r"\x1b(\[[0-9;?]*[ -/]*[@-~]|O.|.)?", re.DOTALL)


class CommandError(ValueError):
    """A command, step or steps file that cannot be sent; the message names the field."""


class Step(NamedTuple):
    """A set point: from ``t`` [s since start] on, send ``command`` (held until the next)."""

    t: float
    command: VelocityCommand


class StepsPlan(NamedTuple):
    """Steps in time order and, if the file gave one, the run's duration [s since start]."""

    steps: tuple[Step, ...]
    duration_s: float | None


class KeyOutcome(NamedTuple):
    """What one teleop key does: the new command, and whether the user asked to quit."""

    command: VelocityCommand
    quit: bool


class RunResult(NamedTuple):
    """How a publishing loop ended; ``status`` is the exit status of the program."""

    status: int
    sent: int  # commands published, the final zero included
    wall_s: float  # s wall time from the first command to the final zero
    reason: str  # "done", "quit", "interrupted", "clock stopped"


# ----------------------------------------------------------------------------- validation
def check_value(value: float, axis: str, where: str = "") -> float:
    """``value`` of ``axis`` ("vx", "vy", "wz") if finite and within ``MAX_COMMAND``.

    Raises :class:`CommandError` naming ``{where}{axis}``.
    """
    limit = float(getattr(MAX_COMMAND, axis))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CommandError(f"{where}{axis}: expected a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise CommandError(f"{where}{axis}: must be finite, got {value}")
    if abs(value) > limit:
        raise CommandError(
            f"{where}{axis}: {value:g} is beyond the limit of ±{limit:g} {UNITS[axis]}"
        )
    return value


def check_command(vx: float, vy: float, wz: float, where: str = "") -> VelocityCommand:
    """A :class:`VelocityCommand` [m/s, m/s, rad/s] after :func:`check_value` of each axis."""
    return VelocityCommand(
        check_value(vx, "vx", where), check_value(vy, "vy", where), check_value(wz, "wz", where)
    )


def _check_time(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CommandError(f"{field}: expected a number of seconds, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise CommandError(f"{field}: must be a finite time >= 0 s, got {value}")
    return value


def _check_order(steps: Sequence[Step], name: str) -> None:
    for i in range(1, len(steps)):
        if steps[i].t < steps[i - 1].t:
            raise CommandError(
                f"{name}[{i}].t: {steps[i].t:g} s comes before the previous {steps[i - 1].t:g} s"
            )


def check_duration(duration_s: float | None, steps: Sequence[Step], field: str) -> None:
    """``CommandError`` if ``duration_s`` [s] is not > 0 or ends before the last step."""
    if duration_s is None:
        return
    if not math.isfinite(duration_s) or duration_s <= 0.0:
        raise CommandError(f"{field}: must be a finite time > 0 s, got {duration_s}")
    if steps and duration_s < steps[-1].t:
        raise CommandError(
            f"{field}: {duration_s:g} s ends before the last step at {steps[-1].t:g} s"
        )


# ----------------------------------------------------------------------------- steps
def parse_step(text: str, where: str = "--step ") -> Step:
    """``"t:vx:vy:wz"`` (s, m/s, m/s, rad/s) as a :class:`Step`; ``CommandError`` if malformed."""
    parts = text.split(":")
    if len(parts) != 4:
        raise CommandError(f"{where}{text!r}: expected t:vx:vy:wz (4 numbers), got {len(parts)}")
    numbers: list[float] = []
    for name, part in zip(("t", *AXES), parts, strict=True):
        try:
            numbers.append(float(part))
        except ValueError as exc:
            raise CommandError(f"{where}{text!r}: {name}: not a number: {part!r}") from exc
    t = _check_time(numbers[0], f"{where}{text!r}: t")
    return Step(t, check_command(*numbers[1:], where=f"{where}{text!r}: "))


def parse_steps(data: Any, source: str = "<memory>") -> StepsPlan:
    """Steps from the parsed content of a steps YAML file.

    Accepted forms (times in s since start, velocities in m/s and rad/s):

    - a list of ``{t, vx, vy, wz}`` entries;
    - a mapping ``{steps: [...], duration: S}`` (``duration`` optional);
    - a scenario file (a mapping with ``commands``): its ``commands`` and ``duration``.

    In an entry ``t`` is required; a left-out axis keeps the previous entry's value (0 at first),
    as in a scenario. ``CommandError`` names the key (``steps[1].vx``) of any problem.
    """
    duration: float | None = None
    if isinstance(data, dict) and "commands" in data:
        from solo_sim_bridge.scenario import parse_scenario  # only for this form

        try:
            scenario = parse_scenario(data, source)
        except ValueError as exc:
            raise CommandError(f"{source}: {exc}") from exc
        steps = tuple(
            Step(c.t, check_command(c.vx, c.vy, c.wz, f"commands[{i}]."))
            for i, c in enumerate(scenario.commands)
        )
        if not steps:
            raise CommandError(f"{source}: commands: no set point")
        return StepsPlan(steps, scenario.duration)
    if isinstance(data, dict):
        for key in data:
            if key not in ("steps", "duration"):
                raise CommandError(f"{source}: {key}: unknown key (allowed: steps, duration)")
        if "steps" not in data:
            raise CommandError(f"{source}: steps: missing")
        if "duration" in data:
            duration = _check_time(data["duration"], f"{source}: duration")
        entries = data["steps"]
    else:
        entries = data
    if not isinstance(entries, list) or not entries:
        raise CommandError(f"{source}: steps: expected a non-empty list of {{t, vx, vy, wz}}")
    held = dict.fromkeys(AXES, 0.0)
    steps_list: list[Step] = []
    for i, entry in enumerate(entries):
        key = f"steps[{i}]"
        if not isinstance(entry, dict):
            raise CommandError(f"{source}: {key}: expected a mapping, got {entry!r}")
        for name in entry:
            if name not in ("t", *AXES):
                raise CommandError(f"{source}: {key}.{name}: unknown key (allowed: t, vx, vy, wz)")
        if "t" not in entry:
            raise CommandError(f"{source}: {key}.t: missing")
        t = _check_time(entry["t"], f"{source}: {key}.t")
        for axis in AXES:
            if axis in entry:
                held[axis] = check_value(entry[axis], axis, f"{source}: {key}.")
        steps_list.append(Step(t, VelocityCommand(held["vx"], held["vy"], held["wz"])))
    _check_order(steps_list, f"{source}: steps")
    check_duration(duration, steps_list, f"{source}: duration")
    return StepsPlan(tuple(steps_list), duration)


def parse_steps_file(path: str | Path) -> StepsPlan:
    """Read a steps YAML file (see :func:`parse_steps`); ``CommandError`` names the problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CommandError(f"cannot read steps file {path}: {exc.strerror}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise CommandError(f"{path}: not valid YAML: {exc}") from exc
    return parse_steps(data, str(path))


def command_at(steps: Sequence[Step], t: float) -> VelocityCommand:
    """The set point in force at ``t`` [s since start]: zero before the first step."""
    current = ZERO
    for step in steps:
        if step.t <= t:
            current = step.command
        else:
            break
    return current


def next_change(steps: Sequence[Step], t: float) -> float | None:
    """The time [s since start] of the first step after ``t``, None if there is none."""
    for step in steps:
        if step.t > t:
            return step.t
    return None


# ----------------------------------------------------------------------------- teleop keys
def apply_key(
    command: VelocityCommand, key: str, limits: VelocityCommand = MAX_COMMAND
) -> KeyOutcome:
    """The effect of one teleop ``key`` on ``command`` [m/s, m/s, rad/s].

    w/s, a/d, q/e change vx, vy, wz by one increment (:data:`TELEOP_INCREMENTS`), clamped to
    ``limits``; space stops; x or Ctrl-C quits (with a zero command); any other key changes
    nothing. Letters are case-insensitive.
    """
    lowered = key.lower()
    if key in TELEOP_QUIT_KEYS or lowered in TELEOP_QUIT_KEYS:
        return KeyOutcome(ZERO, True)
    if key in TELEOP_STOP_KEYS:
        return KeyOutcome(ZERO, False)
    if lowered not in TELEOP_INCREMENTS:
        return KeyOutcome(command, False)
    axis, increment = TELEOP_INCREMENTS[lowered]
    limit = float(getattr(limits, axis))
    value = round(getattr(command, axis) + increment, TELEOP_DECIMALS)
    value = min(limit, max(-limit, value)) + 0.0  # + 0.0 turns -0.0 into 0.0
    return KeyOutcome(command._replace(**{axis: value}), False)


def keys_of(data: bytes) -> list[str]:
    """The keys in a chunk read from a terminal, escape sequences (arrows...) dropped."""
    return list(_ESCAPE_SEQUENCE.sub("", data.decode("utf-8", errors="ignore")))


def format_command(command: VelocityCommand) -> str:
    return f"vx {command.vx:+.2f} m/s  vy {command.vy:+.2f} m/s  wz {command.wz:+.2f} rad/s"


# ----------------------------------------------------------------------------- node
class CmdNode(Node):
    """The ``cmd_vel`` publisher; with ``sim_time`` also ``use_sim_time`` and a ``clock`` reader.

    ``sim_now_s`` is the stamp [s sim time] of the latest ``clock`` message (None before the
    first) and ``clock_wall_s`` the monotonic wall time [s] it arrived.
    """

    def __init__(self, *, sim_time: bool = False, node_name: str = CMD_NODE, **kwargs) -> None:
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if sim_time else []
        super().__init__(node_name, parameter_overrides=overrides, **kwargs)
        self._publisher = self.create_publisher(Twist, topics.CMD_VEL.name, offered(COMMAND_QOS))
        self.topic = self._publisher.topic_name  # resolved (namespace, remapping)
        self.sim_now_s: float | None = None
        self.clock_wall_s: float | None = None
        if sim_time:
            self.create_subscription(Clock, topics.CLOCK.name, self._on_clock, MONITOR_QOS)

    @property
    def clock_topic(self) -> str:
        return self.resolve_topic_name(topics.CLOCK.name)

    def _on_clock(self, msg: Clock) -> None:
        self.sim_now_s = stamp_ns_of(msg.clock) / NS_PER_S
        self.clock_wall_s = time.monotonic()

    def subscriber_count(self) -> int:
        return self._publisher.get_subscription_count()

    def wait_for_subscriber(self, timeout_s: float, stop: threading.Event) -> bool:
        """Wait (at most ``timeout_s`` [s wall]) for one subscriber; True if there is one.

        Discovery runs in the middleware's threads, so no spinning is needed.
        """
        deadline = time.monotonic() + timeout_s
        while self.subscriber_count() < 1 and not stop.is_set():
            if time.monotonic() >= deadline:
                return False
            time.sleep(SUBSCRIBER_POLL_S)
        return self.subscriber_count() >= 1

    def send(self, command: VelocityCommand) -> None:
        self._publisher.publish(twist_to_msg(command.vx, command.vy, command.wz))

    def wait_for_acknowledgement(self, timeout_s: float = ACK_TIMEOUT_S) -> bool:
        """Wait (bounded, ``timeout_s`` [s wall]) until reliable readers have every sample.

        Without it the final zero command can be lost when the node is destroyed right after.
        """
        return self._publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * NS_PER_S)))


# ----------------------------------------------------------------------------- loops
def run_profile(
    node: CmdNode,
    steps: Sequence[Step],
    duration_s: float | None,
    rate_hz: float,
    stop: threading.Event,
    *,
    executor: Any = None,
    sim_time: bool = False,
    clock_timeout_s: float = DEFAULT_WAIT_TIMEOUT_S,
) -> RunResult:
    """Publish ``steps`` (each held until the next) at ``rate_hz`` until ``duration_s``.

    Times are s since the start, on the wall clock, or with ``sim_time`` on ``node.sim_now_s``
    (which must already have a value; ``executor`` is spun to receive the clock). A new set point
    goes out at once, then every ``1 / rate_hz`` s wall. Ends at ``duration_s`` (None: only on
    ``stop``), when ``stop`` is set, or with ``sim_time`` when no clock arrived for
    ``clock_timeout_s`` s wall. The final zero is not sent here (see :func:`finish`).
    """
    period_s = 1.0 / rate_hz
    wall_start = time.monotonic()

    def now_s() -> float:
        if sim_time:
            return node.sim_now_s if node.sim_now_s is not None else 0.0
        return time.monotonic()

    start = now_s()
    next_tick = wall_start
    last: VelocityCommand | None = None
    sent = 0
    status, reason = EXIT_OK, "done"
    while True:
        if stop.is_set():
            status, reason = EXIT_INTERRUPTED, "interrupted"
            break
        # A clock that goes back (replay restarted) counts as the start again, never negative.
        elapsed = now_s() - start
        if elapsed < 0.0:
            start, elapsed = now_s(), 0.0
        if duration_s is not None and elapsed >= duration_s:
            break
        if sim_time and node.clock_wall_s is not None:
            if time.monotonic() - node.clock_wall_s > clock_timeout_s:
                status, reason = EXIT_ERROR, "clock stopped"
                break
        command = command_at(steps, elapsed)
        wall = time.monotonic()
        if command != last or wall >= next_tick:
            node.send(command)
            sent += 1
            last = command
            next_tick = wall + period_s if wall >= next_tick + period_s else next_tick + period_s
        wait_s = next_tick - time.monotonic()
        if not sim_time:
            # Wake for the next set point or the end too, so steps are on time to ~1 ms.
            for t in (next_change(steps, elapsed), duration_s):
                if t is not None:
                    wait_s = min(wait_s, start + t - time.monotonic())
        wait_s = min(max(wait_s, 0.0), SPIN_TIMEOUT_S)
        if executor is not None:
            executor.spin_once(timeout_sec=wait_s)  # returns early on each clock message
        elif wait_s > 0.0:
            time.sleep(wait_s)
    return RunResult(status, sent, time.monotonic() - wall_start, reason)


def finish(node: CmdNode, result: RunResult) -> RunResult:
    """Send the final zero command and wait (bounded) for it to be acknowledged."""
    node.send(ZERO)
    node.wait_for_acknowledgement()
    return result._replace(sent=result.sent + 1)


@contextmanager
def raw_terminal(fd: int) -> Iterator[None]:
    """The terminal of ``fd`` in raw mode for the block, restored afterwards whatever happens."""
    saved = termios.tcgetattr(fd)
    try:
        tty.setraw(fd)
        yield
    finally:
        termios.tcsetattr(fd, termios.TCSADRAIN, saved)


def run_teleop(
    node: CmdNode,
    rate_hz: float,
    stop: threading.Event,
    fd: int,
    out: TextIO,
) -> RunResult:
    """Keyboard teleop on terminal ``fd`` (already raw); status line on ``out``.

    The current command goes out at once when a key changes it, and every ``1 / rate_hz`` s
    wall. Ends on a quit key, on end of input, or when ``stop`` is set (SIGTERM).
    """
    period_s = 1.0 / rate_hz
    wall_start = time.monotonic()
    command = ZERO
    next_tick = wall_start
    sent = 0

    def show() -> None:  # one short line, so that "\r" + clear-line redraws it in any width
        out.write(f"\r\x1b[K{format_command(command)}")
        out.flush()

    out.write(f"{TELEOP_HELP}\r\n")  # raw mode: "\n" alone does not return the carriage
    show()
    status, reason = EXIT_OK, "quit"
    running = True
    while running:
        if stop.is_set():
            status, reason = EXIT_INTERRUPTED, "interrupted"
            break
        wall = time.monotonic()
        if wall >= next_tick:
            node.send(command)
            sent += 1
            next_tick = wall + period_s if wall >= next_tick + period_s else next_tick + period_s
        ready, _, _ = select.select([fd], [], [], max(0.0, next_tick - time.monotonic()))
        if not ready:
            continue
        try:
            data = os.read(fd, TELEOP_READ_BYTES)
        except OSError:  # EIO: the terminal hung up
            data = b""
        if not data:  # end of input (terminal closed)
            break
        previous = command
        for key in keys_of(data):
            outcome = apply_key(command, key)
            command = outcome.command
            if outcome.quit:
                running = False
                break
        if command != previous and running:
            node.send(command)
            sent += 1
            next_tick = time.monotonic() + period_s
            show()
    out.write("\r\n")
    out.flush()
    return RunResult(status, sent, time.monotonic() - wall_start, reason)


# ----------------------------------------------------------------------------- command line
def _axis_type(axis: str) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from exc
        try:
            return check_value(value, axis)
        except CommandError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from exc

    return parse


def _step_type(text: str) -> Step:
    try:
        return parse_step(text, where="")
    except CommandError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from exc


def _number(text: str, lo: float, hi: float, lo_open: bool) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from exc
    low_ok = value > lo if lo_open else value >= lo
    if not math.isfinite(value) or not low_ok or value > hi:
        bound = f"> {lo:g}" if lo_open else f">= {lo:g}"
        raise argparse.ArgumentTypeError(f"must be finite, {bound} and <= {hi:g}, got {text}")
    return value


def _rate(text: str) -> float:
    return _number(text, 0.0, MAX_RATE_HZ, lo_open=True)


def _duration(text: str) -> float:
    return _number(text, 0.0, math.inf, lo_open=True)


def _timeout(text: str) -> float:
    return _number(text, 0.0, math.inf, lo_open=False)


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--rate",
        type=_rate,
        default=DEFAULT_RATE_HZ,
        metavar="HZ",
        help=f"how often the current command is re-sent, Hz wall (default {DEFAULT_RATE_HZ:g})",
    )
    common.add_argument(
        "--wait-timeout",
        type=_timeout,
        default=DEFAULT_WAIT_TIMEOUT_S,
        metavar="S",
        help="longest wait for a subscriber (and, with --sim-time, for /clock) in s wall, then "
        f"start anyway with a warning (default {DEFAULT_WAIT_TIMEOUT_S:g})",
    )
    limits = (
        f"limits: |vx| <= {MAX_COMMAND.vx:g} m/s, |vy| <= {MAX_COMMAND.vy:g} m/s, "
        f"|wz| <= {MAX_COMMAND.wz:g} rad/s"
    )
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Drive the robot: publish geometry_msgs/Twist on cmd_vel (relative name, so "
            "--ros-args remapping and namespaces apply) to a running graph, e.g. one started "
            "by solo-launch. vx, vy in m/s in the heading frame (x forward, y left), wz in "
            "rad/s (counter-clockwise). Waits for a subscriber first; always ends with a zero "
            "command. DDS stays on this machine; set ROS_DOMAIN_ID to the domain of the graph."
        ),
        epilog=(
            "examples:\n"
            f"  {PROG} const --vx 0.3                          walk forward until Ctrl-C\n"
            f"  {PROG} const --vx 0.2 --wz 0.5 --duration 4    turn for 4 s, then stop\n"
            f"  {PROG} steps --step 0:0.3:0:0 --step 2:0.3:0:0.5 --step 4:0:0:0 --duration 5\n"
            f"  {PROG} steps plan.yaml --sim-time              time the steps by /clock\n"
            f"  {PROG} teleop                                  keyboard: {TELEOP_HELP}\n"
            f"  {PROG} const --vx 0.3 --ros-args -r cmd_vel:=/robot/cmd_vel\n"
            "\n"
            "steps file (t in s since start; a left-out axis keeps its previous value;\n"
            "a scenario file's 'commands' are accepted too):\n"
            "  steps:\n"
            "    - {t: 0.0, vx: 0.3}\n"
            "    - {t: 2.0, wz: 0.5}\n"
            "    - {t: 4.0, vx: 0.0, wz: 0.0}\n"
            "  duration: 5.0        # optional, s\n"
            "\n"
            f"{limits}.\n"
            "exit status: 0 done, 1 no /clock (or it stopped) with --sim-time, 2 bad arguments "
            "or steps file, 130 interrupted (Ctrl-C, SIGTERM)."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    modes = parser.add_subparsers(dest="mode", required=True, metavar="MODE")

    const = modes.add_parser(
        "const",
        parents=[common],
        help="send one command at --rate for --duration s (default until Ctrl-C)",
        description="Send one command at --rate Hz for --duration s of wall time, then stop.",
    )
    for axis in AXES:
        const.add_argument(
            f"--{axis}",
            type=_axis_type(axis),
            default=0.0,
            help=f"{UNITS[axis]} (default 0, |{axis}| <= {getattr(MAX_COMMAND, axis):g})",
        )
    const.add_argument(
        "--duration",
        type=_duration,
        metavar="S",
        help="s of wall time (default: until Ctrl-C)",
    )

    steps = modes.add_parser(
        "steps",
        parents=[common],
        help="send timed set points, from a YAML file or --step options",
        description=(
            "Send timed set points, each held until the next (zero before the first), until "
            "--duration (default: the file's duration, else until Ctrl-C)."
        ),
    )
    steps.add_argument("file", nargs="?", type=Path, metavar="FILE.yaml", help="steps file")
    steps.add_argument(
        "--step",
        type=_step_type,
        action="append",
        metavar="T:VX:VY:WZ",
        help="a set point: t [s since start], vx, vy [m/s], wz [rad/s]; repeat, in time order",
    )
    steps.add_argument(
        "--duration",
        type=_duration,
        metavar="S",
        help="end time in s since start (overrides the file's; default until Ctrl-C)",
    )
    steps.add_argument(
        "--sim-time",
        action="store_true",
        help="time steps and --duration by the graph's /clock (use_sim_time) instead of wall "
        "time; fails if no clock arrives within --wait-timeout",
    )

    modes.add_parser(  # only the common options
        "teleop",
        parents=[common],
        help=f"keyboard teleop in this terminal ({TELEOP_HELP})",
        description=(
            "Keyboard teleop (needs an interactive terminal): w/s vx ±0.05 m/s, a/d vy "
            "±0.05 m/s, q/e wz ±0.1 rad/s, space stop, x or Ctrl-C quit."
        ),
    )
    return parser


class Options(NamedTuple):
    """The validated command line."""

    mode: str
    steps: tuple[Step, ...]
    duration_s: float | None
    rate_hz: float
    wait_timeout_s: float
    sim_time: bool


def parse_options(argv: Sequence[str]) -> Options:
    """Parse and validate ``argv`` (no program name, no ROS arguments).

    Raises ``SystemExit(2)`` with argparse's message (usage plus one error line naming the
    option) on bad input, ``CommandError`` for a bad steps file or step sequence.
    """
    ns = build_parser().parse_args(list(argv))
    if ns.mode == "const":
        steps = (Step(0.0, VelocityCommand(ns.vx, ns.vy, ns.wz)),)
        return Options("const", steps, ns.duration, ns.rate, ns.wait_timeout, False)
    if ns.mode == "teleop":
        return Options("teleop", (), None, ns.rate, ns.wait_timeout, False)
    if ns.file is not None and ns.step:
        raise CommandError("steps: give FILE.yaml or --step options, not both")
    if ns.file is None and not ns.step:
        raise CommandError("steps: give FILE.yaml or at least one --step T:VX:VY:WZ")
    if ns.file is not None:
        plan = parse_steps_file(ns.file)
        duration = plan.duration_s if ns.duration is None else ns.duration
        check_duration(duration, plan.steps, "--duration")
        return Options("steps", plan.steps, duration, ns.rate, ns.wait_timeout, ns.sim_time)
    steps = tuple(ns.step)
    _check_order(steps, "--step")
    check_duration(ns.duration, steps, "--duration")
    return Options("steps", steps, ns.duration, ns.rate, ns.wait_timeout, ns.sim_time)


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_USAGE


def _info(message: str) -> None:
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _stdin_tty_fd() -> int | None:
    """The file descriptor of stdin if it is an interactive terminal, else None."""
    try:
        fd = sys.stdin.fileno()
    except (AttributeError, ValueError, OSError):
        return None
    return fd if os.isatty(fd) else None


@contextmanager
def _stop_on_signals(stop: threading.Event) -> Iterator[None]:
    """SIGINT and SIGTERM set ``stop`` (so the loops can still send the zero command)."""
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stop.set())
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _wait_for_clock(node: CmdNode, executor: Any, timeout_s: float, stop: threading.Event) -> bool:
    deadline = time.monotonic() + timeout_s
    while node.sim_now_s is None and not stop.is_set():
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            break
        executor.spin_once(timeout_sec=min(SPIN_TIMEOUT_S, remaining))
    return node.sim_now_s is not None


def _describe(options: Options) -> str:
    until = "until Ctrl-C" if options.duration_s is None else f"for {options.duration_s:g} s"
    clock = " of sim time" if options.sim_time and options.duration_s is not None else ""
    if options.mode == "const":
        return f"sending {format_command(options.steps[0].command)} {until}{clock}"
    return f"sending {len(options.steps)} set points {until}{clock}"


def main(args: Sequence[str] | None = None) -> int:
    """``solo-cmd MODE [options] [--ros-args ...]``; ``args`` excludes the program name.

    Returns the exit status (0 done, 1 clock problem, 2 bad input, 130 interrupted).
    """
    argv = list(sys.argv[1:] if args is None else args)
    try:
        options = parse_options(remove_ros_args([PROG, *argv])[1:])
    except CommandError as exc:
        return _error(str(exc))
    tty_fd = None
    if options.mode == "teleop":
        tty_fd = _stdin_tty_fd()
        if tty_fd is None:
            return _error(
                "teleop needs an interactive terminal, but stdin is not a TTY "
                "(from a script use 'solo-cmd const' or 'solo-cmd steps')"
            )

    try:
        configure_local_dds()
    except ValueError as exc:  # a malformed ROS_DOMAIN_ID of the user
        return _error(str(exc))
    # rclpy's own handlers would shut the context down on Ctrl-C, and then the final zero
    # command could not be published: the loops watch `stop` instead.
    rclpy.init(args=[PROG, *argv], signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    node: CmdNode | None = None
    executor = None
    result = RunResult(EXIT_OK, 0, 0.0, "done")
    started = False
    try:
        with _stop_on_signals(stop):
            node = CmdNode(sim_time=options.sim_time)
            if options.sim_time:
                executor = make_executor()
                executor.add_node(node)
                if not _wait_for_clock(node, executor, options.wait_timeout_s, stop):
                    if stop.is_set():
                        return EXIT_INTERRUPTED
                    print(
                        f"{PROG}: error: no message on {node.clock_topic} within "
                        f"{options.wait_timeout_s:g} s; is the simulation running "
                        "(same ROS_DOMAIN_ID)?",
                        file=sys.stderr,
                    )
                    return EXIT_ERROR
            _info(f"waiting up to {options.wait_timeout_s:g} s for a subscriber on {node.topic}")
            if not node.wait_for_subscriber(options.wait_timeout_s, stop):
                if stop.is_set():
                    return EXIT_INTERRUPTED
                _info(f"warning: no subscriber on {node.topic}; publishing anyway")
            started = True
            if tty_fd is not None:  # teleop; the terminal was checked before rclpy.init
                with raw_terminal(tty_fd):
                    result = run_teleop(node, options.rate_hz, stop, tty_fd, sys.stdout)
            else:
                _info(_describe(options))
                result = run_profile(
                    node,
                    options.steps,
                    options.duration_s,
                    options.rate_hz,
                    stop,
                    executor=executor,
                    sim_time=options.sim_time,
                    clock_timeout_s=options.wait_timeout_s,
                )
                if result.reason == "clock stopped":
                    _info(f"warning: no /clock for {options.wait_timeout_s:g} s; stopping")
            result = finish(node, result)
    except (KeyboardInterrupt, ExternalShutdownException):
        result = result._replace(status=EXIT_INTERRUPTED, reason="interrupted")
        if node is not None and started and rclpy.ok():
            result = finish(node, result)
    finally:
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if started and node is not None:
        print(
            f"{PROG}: {result.reason}: sent {result.sent} commands on {node.topic} in "
            f"{result.wall_s:.2f} s, the last one zero"
        )
    return result.status


if __name__ == "__main__":
    raise SystemExit(main())
