"""``solo-launch``: bring up the whole graph for one scenario, record it, print a summary.

In lockstep the sim bridge and every control node run as their own process by default (the
layout of a real robot, where a crashed controller does not take the driver down). In realtime
the four walking controllers share one process by default (``--layout controllers``,
:mod:`solo_sim_bridge.controllers`: one DDS participant, far fewer deliveries), beside the sim
bridge's. ``--single-process`` runs everything in this one process (one ``EventsExecutor``).
Outside that layout the recorder is a supervised process of its own too: if it dies, the file
written so far stays readable up to its last chunk and a restarted recorder continues the run in
``NAME.1.mcap``, ``NAME.2.mcap``...
The launcher itself always runs a monitor: it counts every topic for the summary when nothing
records, and only reads the clock when a recorder process does (its status file gives the
counts). The sim bridge waits for the recorder before the first tick, so the recording starts
at tick 0.

Nothing here decides *what* happens in the run: the scenario file does (played by the sim
bridge at exact sim times), and every node keeps its own defaults unless ``--params`` says
otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import functools
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from solo_msgs_py import topics
from solo_msgs_py.local_dds import configure_local_dds
from solo_msgs_py.params import (
    CONFIG_ERROR_EXIT,
    CONFIG_ERROR_MARK,
    REFUSED_PARAMETER_ERRORS,
    STRICT_PARAMETERS_VARIABLE,
    reject_undeclared_parameters,
)
from solo_msgs_py.qos import LATEST_INPUTS_PARAMETER
from solo_msgs_py.spinning import SPINNING_MESSAGE, spin_some
from solo_sim_bridge.bag import absolute_topic
from solo_sim_bridge.cpu_wakeup import cpu_wakeup_latency, parse_latency_us
from solo_sim_bridge.realtime_period import (
    beyond_sizing,
    core_cost_us,
    parse_period,
    period_for,
    slow_machine_warning,
)
from solo_sim_bridge.realtime_priority import (
    REALTIME_FIFO_PRIORITY,
    FifoScheduling,
    parse_priority,
)
from solo_sim_bridge.resources import SETTLE_S, ResourceMonitor
from solo_sim_bridge.scenario import Scenario, ScenarioError, load_scenario

# Realtime defaults (a user's --params wins). On a 2-core machine the graph cannot keep 2 ms
# ticks (lockstep RTF ~0.5 with one process per node): at 2 ms, 98 % of realtime ticks were late,
# commands 5+ ticks old, and the trot fell within 1.5 s. At 4 ms 30-95 % of the commands came
# in time, depending on the hour. At 6 ms, in the same slow hour, three 60 s soaks had 7-25 %
# of the commands late against 62-74 % at 4 ms, and fell at 19.7, 44.0 and 3.3 s against 3.2,
# 2.7 and 3.8 s; lockstep trots at 6 ms track as well as at 4 ms. The stance MPC predicts the
# base one tick ahead for the late commands (StanceControllerConfig.latency_s), the swing node
# computes its torques for the joints and references of that moment (solo_swing.preview), and
# keeps its model. That is on a machine fast enough for 6 ms: on a slower one --realtime-period
# auto (the default) picks a longer tick (solo_sim_bridge/realtime_period.py).
REALTIME_CONTROL_PERIOD_S = 0.006
# With a command latency of most of a tick, MPC forces held for lockstep's 20 ms (every 4th 6 ms
# tick) let the base roll and bounce. Lockstep fault model (6 ms ticks, each command 5 ms into
# its tick, 30 % of them 1-2 ticks later still; seeds 0, 1, 3, 5 of a 20 s soak cycle): a solve
# every 24 ms fell in 3 of 4 runs, with 17-19 % of stance-leg ticks off the floor; every 12 ms
# and every 6 ms in none, 13-16 % and 12-13 %. A solve costs about 1 ms on the stance node's
# path to the command: realtime 60 s soaks in one hour had 17 % of commands late solving every
# 20 ms, 35 % every 2 ticks and 50 % every tick, so every 2 ticks.
REALTIME_SOLVE_EVERY_TICKS = 2
# The MPC horizon in realtime: 10 steps of 30 ms, 0.3 s (one trot period; lockstep: 16 x 20 ms,
# 0.32 s) in 5/8 of the unknowns. MPC bench: median solve 0.54 against 0.79 ms, p99 1.19
# against 1.92 ms. Lockstep fault model (as above; seeds 0, 1, 3, 5): no fall with either,
# stance-leg ticks off the floor 11.7-13.3 % against 12.8-16.1 %, the soak cycle's sideways
# 0.2 m/s tracked at 0.197 against 0.132 m/s (seed 0); the demo under the same faults 0.183
# against 0.119 m/s sideways, the rest within 0.01. The gait node's contact schedule follows.
REALTIME_MPC_HORIZON = (10, 0.03)  # (steps, s per step)
# s between two plans of the gait node in lockstep (solo_gait.node, plan_period): every 3rd 2 ms
# tick. The swing, stance and estimator nodes carry the newest plan over the ticks between
# (solo_msgs_py.extrapolate.plan_at), and the gait node's own cost, the plan's deliveries and
# their decoding fall by two thirds. Round 19, interleaved pairs of 4 s trots against a plan
# every tick, one process: 10 ms 1.29x (median of 5, 1.02-1.55x), 8 ms 1.09x, 6 ms 1.08x, all
# in this VM's noise; but 10 ms made the walk-like gaits rougher (duty_transition's RMS base
# angular acceleration +17 % in each of 6 runs, both transitions) and 8 ms raised the peaks
# going back from the walk to the trot (107 against 79 rad/s^2, median of 6); 6 ms measured
# as every tick does (see the README's round 19). Realtime plans every tick, as before.
LOCKSTEP_PLAN_PERIOD_S = 0.006
# µs of CPU wake-up latency held in realtime (cpu_wakeup.py): 0 keeps idle cores polling, so a
# node's code is still in cache at the next tick. 40 s realtime soaks, same hour: 59 % of the
# commands late and a fall at 5.4 s without it, 10.6 % late and no fall with it.
REALTIME_WAKEUP_LATENCY_US = 0
AUTO_WAKEUP_LATENCY = object()  # --cpu-wakeup-latency not given: decided by --mode
AUTO_PRIORITY = object()  # --realtime-priority not given: decided by --mode
RESPAWN_LIMIT = 5  # restarts of one node before the run gives up on it
RESPAWN_BACKOFF_S = (0.2, 0.5, 1.0, 2.0, 4.0)  # s wall before restart n (launch_ros-like respawn)
STOP_GRACE_S = 3.0  # s: SIGINT -> SIGTERM -> SIGKILL steps when stopping a child
DRAIN_S = 1.0  # s wall: keep recording after the bridge finished, so the last ticks land
DRAIN_MAX_S = 10.0  # s wall: longest wait for the observers' counts to settle after the run
DRAIN_QUIET_S = 0.5  # s wall without a new message that counts as settled
# Niceness of the launcher's counting monitor in lockstep with one process per node: it only
# listens, so it takes the CPU the control chain leaves idle instead of competing with it on
# two cores. In realtime it keeps 0. The recorder process is never lowered: at niceness 19 it
# fell seconds behind the graph on two cores, and a SIGKILL then lost all of that backlog.
LOCKSTEP_OBSERVER_NICENESS = 19
# A recorder process whose status shows the clock more than DEAF_SIM_LAG_S of sim time behind
# the launcher's monitor, DEAF_GRACE_S after it started, is restarted into the next numbered
# file. Fast DDS 2.14 now and then never matches a restarted recorder's participant with the
# sim bridge's (the graph does not even list the publishers, so re-subscribing cannot help);
# a new process gets a new participant. A recorder that is behind but still hears the clock
# advance (DEAF_STALL_S wall of no progress counts as not hearing) is busy, not deaf: a
# restart would lose its backlog (seen: 2.5 s of a recording lost, a recorder run at niceness
# 10 in a trial, starved by CPU in a slow stretch of a realtime soak and more than 1 s behind).
DEAF_SIM_LAG_S = 1.0
DEAF_GRACE_S = 3.0
DEAF_STALL_S = 2.0
DEAF_CHECK_PERIOD_S = 0.5  # s wall: a recorder rewrites its status once per flush (0.1 s)
# The same Fast DDS fault can leave a restarted *controller* without a match (most likely what
# CI saw once: after an estimator restart the gait never resumed, and the robot stood for the
# rest of the run; 20 kills here did not reproduce it). A restarted controller whose output
# topic nobody has heard MUTE_GRACE_S of wall time after it logged SPINNING_MESSAGE, while its
# inputs flowed and the clock went on by more than MUTE_SIM_LAG_S, is stopped and restarted
# like a dead one. Counting from "spinning", not from the start, keeps the 2-5 s a restarted
# node takes to import on a loaded 2-core machine out of the grace; discovery then takes
# about 0.5 s (fastdds_profile.xml).
MUTE_GRACE_S = 3.0
MUTE_SIM_LAG_S = 0.5
POLL_S = 0.05  # s: executor spin granularity of the launcher
# s wall a sim clock that ran may stand still before the launcher calls the sim bridge hung. The
# bridge never pauses that long on its own: in lockstep it steps on after 0.5 s without a
# command (2 s for a gait change the gait node does not answer), in realtime it follows the
# wall clock.
BRIDGE_STALL_S = 20.0
EXIT_OK, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 130


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: its name, the module run as ``python -m``, its factory."""

    name: str
    module: str
    factory: Callable[..., Any]
    output: topics.TopicSpec | None = None  # published every tick: shows the node is heard
    inputs: tuple[topics.TopicSpec, ...] = ()  # while these flow, ``output`` must too


def _bridge_factory(**kw: Any) -> Any:
    from solo_sim_bridge.node import SimBridgeNode

    return SimBridgeNode(**kw)


def _stance_factory(**kw: Any) -> Any:
    from solo_mpc.node import StanceNode

    return StanceNode(**kw)


def _estimator_factory(**kw: Any) -> Any:
    from solo_estimator.node import EstimatorNode

    return EstimatorNode(**kw)


def _gait_factory(**kw: Any) -> Any:
    from solo_gait.node import GaitNode

    return GaitNode(**kw)


def _swing_factory(**kw: Any) -> Any:
    from solo_swing.node import SwingNode

    return SwingNode(**kw)


RECORDER = NodeSpec(topics.RECORDER_NODE, "solo_sim_bridge.recorder", lambda **kw: None)
BRIDGE = NodeSpec(topics.SIM_BRIDGE_NODE, "solo_sim_bridge.node", _bridge_factory)
# Inputs: what a node cannot answer a tick without (the stance node holds the robot standing on
# the joints alone when the others are missing).
STANCE = NodeSpec(
    topics.STANCE_NODE, "solo_mpc.node", _stance_factory,
    output=topics.JOINT_COMMANDS, inputs=(topics.JOINT_STATES,),
)  # fmt: skip
ESTIMATOR = NodeSpec(
    topics.ESTIMATOR_NODE, "solo_estimator.node", _estimator_factory,
    output=topics.STATE_ESTIMATE, inputs=(topics.JOINT_STATES, topics.IMU),
)  # fmt: skip
GAIT = NodeSpec(
    topics.GAIT_NODE, "solo_gait.node", _gait_factory,
    output=topics.GAIT_PLAN, inputs=(topics.JOINT_STATES, topics.STATE_ESTIMATE),
)  # fmt: skip
SWING = NodeSpec(
    topics.SWING_NODE, "solo_swing.node", _swing_factory,
    output=topics.SWING_TORQUES,
    inputs=(topics.JOINT_STATES, topics.STATE_ESTIMATE, topics.GAIT_PLAN),
)  # fmt: skip

GRAPHS: dict[str, tuple[NodeSpec, ...]] = {
    # The robot stands on the standing controller alone: the foundation graph.
    "stand": (STANCE,),
    # The whole locomotion graph on estimated state: estimator, gait, swing, stance MPC.
    "walk": (ESTIMATOR, GAIT, SWING, STANCE),
}


def graph_nodes(graph: str) -> tuple[NodeSpec, ...]:
    return GRAPHS[graph]


# Process layouts: one process per node, the walking graph's four controllers in one process
# (solo_sim_bridge/controllers.py), or everything in the launcher's process.
LAYOUTS = ("nodes", "controllers", "single")
CONTROLLERS = NodeSpec(
    "controllers", "solo_sim_bridge.controllers", lambda **kw: None,
    output=topics.JOINT_COMMANDS, inputs=(topics.JOINT_STATES,),
)  # fmt: skip


def resolve_layout(args: argparse.Namespace) -> str:
    """``--layout``, or by default: ``single`` with ``--single-process``, ``controllers`` for
    the walking graph in realtime (see controllers.py), else ``nodes``. ``ValueError`` when
    ``--single-process`` contradicts ``--layout``."""
    if args.single_process:
        if args.layout not in (None, "single"):
            raise ValueError(f"--single-process contradicts --layout {args.layout}")
        return "single"
    if args.layout is not None:
        return args.layout
    return "controllers" if args.mode == "realtime" and args.graph == "walk" else "nodes"


def process_specs(graph: str, layout: str) -> tuple[NodeSpec, ...]:
    """The controller processes the launcher starts and supervises for ``graph``."""
    nodes = graph_nodes(graph)
    return (CONTROLLERS,) if layout == "controllers" and len(nodes) > 1 else nodes


# --------------------------------------------------------------------------- parameters
def node_parameters(
    graph: str,
    scenario_path: Path,
    mode: str,
    summary_path: Path,
    user_params: dict[str, dict[str, Any]],
    scenario_gait: str = "stand",
    observers: tuple[str, ...] = (topics.RECORDER_NODE,),
    realtime_period_s: float = REALTIME_CONTROL_PERIOD_S,
) -> dict[str, dict[str, Any]]:
    """Parameters of every node: the launcher's wiring, then the user's ``--params`` on top.

    In realtime the bridge ticks every ``realtime_period_s`` (a ``--params`` control_period
    wins), and the estimator, the MPC's tick and the swing and stance nodes' latency
    compensation (one tick) follow whichever period is in force, unless set themselves."""
    controllers = graph_nodes(graph)
    params: dict[str, dict[str, Any]] = {}
    for spec in controllers:
        params[spec.name] = {"use_sim_time": True}
    if any(s.name == topics.STANCE_NODE for s in controllers):
        params[topics.STANCE_NODE]["controller"] = "stand" if graph == "stand" else "mpc"
    if any(s.name == topics.GAIT_NODE for s in controllers):
        params[topics.GAIT_NODE]["gait"] = scenario_gait
        if mode == "lockstep":
            params[topics.GAIT_NODE]["plan_period"] = LOCKSTEP_PLAN_PERIOD_S
        if topics.ESTIMATOR_NODE in params:  # the estimator waits for the plan from tick 1 on
            params[topics.ESTIMATOR_NODE]["gait_plan_expected"] = True
    expected = [s.name for s in controllers] + list(observers)
    params[topics.SIM_BRIDGE_NODE] = {
        "use_sim_time": False,
        "mode": mode,
        "scenario_path": str(scenario_path),
        "summary_path": str(summary_path),
        "expected_nodes": ",".join(expected),
    }
    if mode == "realtime":
        # Nobody waits for anybody: a node that fell behind goes on from the newest sample.
        for values in params.values():
            values[LATEST_INPUTS_PARAMETER] = True
        params[topics.SIM_BRIDGE_NODE]["control_period"] = realtime_period_s
        if graph == "walk":
            # The MPC solves every REALTIME_SOLVE_EVERY_TICKS ticks (its control_dt is the
            # bridge's period, set below), not every 20 ms as in lockstep: see the constant.
            params[topics.STANCE_NODE]["stance.solve_every_ticks"] = REALTIME_SOLVE_EVERY_TICKS
            steps, step_dt = REALTIME_MPC_HORIZON
            for mpc in ("mpc", "mpc_stand"):
                params[topics.STANCE_NODE][f"{mpc}.horizon_steps"] = steps
                params[topics.STANCE_NODE][f"{mpc}.dt"] = step_dt
            params[topics.GAIT_NODE]["horizon_steps"] = steps
            params[topics.GAIT_NODE]["horizon_dt"] = step_dt
            # The adaptation law assumes a torque acts when it is computed; late commands bias
            # it (lockstep, 4 ms ticks, one tick of delay: swing-foot error 8.4 mm RMS adapting,
            # 5.7 mm with the URDF model held).
            params[topics.SWING_NODE]["adapt"] = False
    for node, values in user_params.items():
        if node not in params:
            raise ValueError(f"--params: no node named {node!r} in the graph ({', '.join(params)})")
        params[node].update(values)
    period = params[topics.SIM_BRIDGE_NODE].get("control_period")
    estimator = params.get(topics.ESTIMATOR_NODE)
    if period is not None and estimator is not None:
        # The estimator pairs each tick with the plan of the tick before: same period.
        estimator.setdefault("control_period", period)
    stance = params.get(topics.STANCE_NODE)
    if mode == "realtime" and period is not None and stance is not None and graph == "walk":
        stance.setdefault("stance.control_dt", period)  # the MPC's tick is the bridge's
        # A command acts one tick after the state it was computed from.
        stance.setdefault("stance.latency_s", period)
        params[topics.SWING_NODE].setdefault("latency_s", period)
    return params


# Parameters every node has from rclpy itself, left out of --list-params.
RCLPY_PARAMETERS = ("start_type_description_service",)


def _yaml_value(value: Any) -> str:
    """One parameter value as YAML flow text (yaml ends a lone scalar with a document end)."""
    return yaml.safe_dump(value, default_flow_style=True).removesuffix("\n...\n").strip()


def list_parameters(graph: str) -> str:
    """Every parameter of ``graph``'s nodes and the sim bridge with its default and meaning, as
    a ROS 2 params YAML: the nodes are built once, in a context of their own, and asked."""
    import rclpy
    from rclpy.context import Context

    from solo_gait.node import TEMPLATE_DEFAULT_PARAMETERS

    configure_local_dds()
    wired = {
        mode: node_parameters(graph, Path("scenario.yaml"), mode, Path("summary.json"), {})
        for mode in ("lockstep", "realtime")
    }
    context = Context()
    rclpy.init(context=context, args=["--ros-args", "--log-level", "warn"])
    out = [
        f"# Every parameter of the {graph!r} graph's nodes, at its default: a --params file to",
        "# copy from (keep only what you change). The lines commented out are set by solo-launch",
        "# itself (a --params value for one of them replaces the launcher's) or have no single",
        "# default.",
    ]
    try:
        for spec in (*graph_nodes(graph), BRIDGE):
            node = spec.factory(context=context)
            try:
                names = sorted(set(node.get_parameters_by_prefix("")) - set(RCLPY_PARAMETERS))
                descriptions = node.describe_parameters(names)
                values = [node.get_parameter(n).value for n in names]
            finally:
                node.destroy_node()
            out += [f"{spec.name}:", "  ros__parameters:"]
            for name, value, descriptor in zip(names, values, descriptions, strict=True):
                notes = [descriptor.description] if descriptor.description else []
                # What the launcher wires is left commented out, so the whole file as --params
                # is a run at the defaults.
                prefix = "    "
                if name in wired["lockstep"].get(spec.name, {}):
                    notes.append("set by solo-launch")
                    prefix = "    # "
                elif name in wired["realtime"].get(spec.name, {}):
                    notes.append("solo-launch sets it in realtime")
                    prefix = "    # "
                elif spec.name == topics.GAIT_NODE and name in TEMPLATE_DEFAULT_PARAMETERS:
                    prefix = "    # "  # its description says why: the value shown is stand's
                line = f"{prefix}{name}: {_yaml_value(value)}"
                out.append(f"{line:<52}  # {'; '.join(notes)}" if notes else line)
    finally:
        rclpy.shutdown(context=context)
    return "\n".join(out) + "\n"


def load_user_params(path: Path | None) -> dict[str, dict[str, Any]]:
    """A ROS 2 params YAML (``node: {ros__parameters: {...}}``) as ``{node: {name: value}}``."""
    if path is None:
        return {}
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping of node names")
    out: dict[str, dict[str, Any]] = {}
    for node, section in data.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ValueError(f"{path}: {node}: expected a 'ros__parameters' mapping")
        if "*" in str(node):
            raise ValueError(
                f"{path}: {node}: solo-launch takes one section per node name (e.g. "
                "swing_controller), not wildcards; it sets use_sim_time itself"
            )
        out[str(node).lstrip("/")] = dict(section["ros__parameters"])
    return out


def write_params_file(params: dict[str, dict[str, Any]], path: Path) -> None:
    path.write_text(yaml.safe_dump({n: {"ros__parameters": p} for n, p in params.items()}))


# --------------------------------------------------------------------------- children
def _die_with_parent() -> None:
    """In the child: get SIGTERM when the launcher dies, so no process is left behind."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGTERM)


MAX_ECHOED_WARNINGS = 20  # per child; the rest are in its log only


class ChildOutput:
    """Which lines of a child's output the launcher echoes to its own stderr (the child's log
    keeps every line): ``[ERROR]`` lines, the first ``MAX_ECHOED_WARNINGS`` ``[WARN]`` lines,
    and of each traceback its exception line, with the log to read the rest in.

    A traceback that ends in ``KeyboardInterrupt`` is not echoed nor counted: it is what a child
    prints when the launcher (or a Ctrl-C) stops it while it is still importing its modules,
    before its handlers are in place. Echoed, a run that stopped at once on another node's
    refused parameter showed a bare ``[state_estimator] Traceback (most recent call last):``,
    the only line of a traceback that was echoed before.
    """

    def __init__(self, log_path: Path) -> None:
        self.log_path = log_path
        self.warnings = 0
        self.errors = 0
        self._in_traceback = False

    def feed(self, line: str) -> str | None:
        """The text to echo for one output ``line`` (with its newline), or None."""
        if line.startswith("Traceback (most recent call last):"):
            self._in_traceback = True
            return None
        if self._in_traceback:
            if line[:1] in (" ", "\t"):
                return None  # a frame or a source line of the traceback
            self._in_traceback = False
            if line.startswith("KeyboardInterrupt"):
                return None
            self.errors += 1
            return f"Traceback, ending in: {line.rstrip()} (the whole of it in {self.log_path})\n"
        if "[ERROR]" in line:
            self.errors += 1
            return line
        if "[WARN]" in line:
            self.warnings += 1
            return line if self.warnings <= MAX_ECHOED_WARNINGS else None
        return None


class Child:
    """A node process; its output goes to a log file, errors and warnings also to stderr
    (:class:`ChildOutput`)."""

    def __init__(
        self,
        spec: NodeSpec,
        params_file: Path,
        log_dir: Path,
        incarnation: int = 0,
        extra_ros_args: tuple[str, ...] = (),
    ) -> None:
        self.spec = spec
        self.incarnation = incarnation
        self.started_at = time.monotonic()
        self.monitor_ns_at_start: int | None = None  # the launcher's clock then (see Supervisor)
        self.counts_at_start: dict[str, int] = {}  # heard on its output and inputs by then
        self.heard = False  # its output was heard since it started (see Supervisor)
        self.up_at: float | None = None  # time.monotonic() when its log said SPINNING_MESSAGE
        suffix = f".{incarnation}" if incarnation else ""
        self.log_path = log_dir / f"{spec.name}{suffix}.log"
        cmd = [sys.executable, "-m", spec.module, "--ros-args", "--params-file", str(params_file)]
        cmd += list(extra_ros_args)
        self.process = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            preexec_fn=_die_with_parent,
            text=True,
            bufsize=1,
        )
        self.output = ChildOutput(self.log_path)
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    @property
    def errors(self) -> int:
        return self.output.errors

    @property
    def warnings(self) -> int:
        return self.output.warnings

    def _pump(self) -> None:
        assert self.process.stdout is not None
        with open(self.log_path, "w") as log:
            for line in self.process.stdout:
                log.write(line)
                log.flush()
                if self.up_at is None and SPINNING_MESSAGE in line:
                    self.up_at = time.monotonic()
                echo = self.output.feed(line)
                if echo is not None:
                    sys.stderr.write(f"[{self.spec.name}] {echo}")

    def poll(self) -> int | None:
        return self.process.poll()

    def stop(self) -> int:
        """SIGINT, then SIGTERM, then SIGKILL, each after a grace period. Returns the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.process.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                self.process.send_signal(sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=STOP_GRACE_S)
        code = self.process.wait()
        self._thread.join(timeout=1.0)
        return code


# --------------------------------------------------------------------------- summary
LAYOUT_TEXT = {
    "nodes": "one process per node",
    "controllers": "controllers in one process",
    "single": "single process",
}


def format_summary(summary: dict[str, Any]) -> str:
    run = summary.get("bridge", {})
    lines = [
        f"solo-launch: {summary['scenario']} ({summary['mode']}, "
        f"{LAYOUT_TEXT[summary.get('layout', 'nodes')]})",
    ]
    if not run:
        lines.append("  the sim bridge wrote no summary (it failed to start or was killed)")
    else:
        sim, wall = run["sim_time_s"], run["wall_time_s"]
        paced = run.get("paced")
        lines.append(
            f"  sim time {sim:.3f} s   wall time {wall:.2f} s   "
            f"real-time factor {run['real_time_factor']:.2f}"
            + (
                f" (paced by the wall clock from {paced['from_sim_time_s']:.1f} s: "
                f"{paced['real_time_factor']:.3f})"
                if paced
                else ""
            )
        )
        fell = f"FELL at t = {run['fall_time_s']:.3f} s" if run["fell"] else "no fall"
        lo, hi = run.get("base_height_min_m"), run.get("base_height_max_m")
        heights = f"base height {lo:.4f}..{hi:.4f} m" if lo is not None else ""
        lines.append(f"  robot: {fell}; {heights}")
        lines.append(
            f"  commands: {run['commands_accepted']} accepted, {run['commands_rejected']} "
            f"rejected, {run['lockstep_timeouts']} lockstep timeouts, "
            f"{run['watchdog_activations']} watchdog activations"
        )
        if run.get("gait_changes_sent") or run.get("gait_changes_failed"):
            lines.append(
                f"  gait changes: {run['gait_changes_sent']} applied, "
                f"{run['gait_changes_failed']} failed; pushes: {run['pushes_applied']}"
            )
        realtime = run.get("realtime")
        if realtime:
            latency = realtime.get("command_latency_ms") or {}
            lines.append(
                f"  realtime: {realtime['deadline_misses']} deadline misses in "
                f"{realtime['steps']} ticks; command latency median {latency.get('median')} ms, "
                f"p99 {latency.get('p99')} ms; {realtime['skipped_ticks']} ticks skipped"
            )
    period = summary.get("realtime_period")
    if period:
        how = period["source"]
        if period.get("core_cost_us") is not None:
            how += f": the cores take {period['core_cost_us']:.0f} µs per tick on this machine"
            if beyond_sizing(period["core_cost_us"]):
                how += ", more than this tick is sized for"
        lines.append(f"  control period {period['period_s'] * 1e3:g} ms ({how})")
    wakeup = summary.get("cpu_wakeup_latency") or {}
    if wakeup.get("requested_us") is not None:
        held = "held" if wakeup.get("held") else f"NOT held: {wakeup.get('detail')}"
        lines.append(f"  CPU wake-up latency <= {wakeup['requested_us']} µs: {held}")
    priority = summary.get("realtime_priority") or {}
    if priority.get("requested") is not None:
        if priority.get("held"):
            threads = ", ".join(f"{n} {k}" for n, k in priority.get("threads", {}).items())
            lines.append(f"  {priority['detail']}: {threads} threads")
        else:
            lines.append(f"  realtime priority NOT held: {priority.get('detail')}")
    growth = [
        (r["growth_after_settle_pct"], name)
        for name, r in summary.get("resources", {}).items()
        if r["growth_after_settle_pct"] is not None
    ]
    if growth:
        worst, name = max(growth)
        lines.append(f"  memory: largest RSS growth after 30 s {worst:+.1f} % ({name})")
    record = summary.get("record")
    lines.append(f"  recording: {record}" if record else "  recording: none (--record PATH)")
    sim_time = run.get("sim_time_s", 0.0) if run else 0.0
    lines.append(f"  {'topic':24s} {'messages':>9s} {'rate [Hz sim]':>14s}")
    for topic, n in summary["topic_counts"].items():
        rate = f"{n / sim_time:.1f}" if sim_time > 0 else "-"
        lines.append(f"  {topic:24s} {n:9d} {rate:>14s}")
    for fault in summary.get("nodes", {}).get("faults", []):
        at = f"t = {fault['sim_time_s']:.3f} s" if fault.get("sim_time_s") is not None else "start"
        if fault.get("restarted"):
            lines.append(f"  fault: {fault['node']} restarted at {at}")
        else:
            lines.append(f"  fault: {fault['node']} died (exit {fault['exit_code']}) at {at}")
    for name, info in summary.get("nodes", {}).items():
        if name == "faults":
            continue
        if info.get("errors") or info.get("exit_code") not in (0, None, -2, -15):
            lines.append(
                f"  node {name}: exit {info.get('exit_code')}, {info.get('errors', 0)} errors "
                f"(log {info.get('log')})"
            )
    lines.append(f"  status: {summary['status']}")
    return "\n".join(lines)


# --------------------------------------------------------------------------- run
def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="solo-launch",
        description=(
            "Start the MuJoCo sim bridge and the Solo-12 control nodes, play a scenario, "
            "record every topic to MCAP and print a summary. Exits 0 when the run completed "
            "(also when the robot fell: the summary says so), non-zero on an error."
        ),
        epilog=(
            "examples:\n"
            "  solo-launch --scenario scenarios/stand.yaml --record bags/stand.mcap\n"
            "  solo-launch --scenario my.yaml --mode realtime --single-process\n"
            "DDS stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a per-run "
            "ROS_DOMAIN_ID) unless SOLO_ALLOW_NETWORK=1."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scenario", type=Path, help="scenario YAML file (required to run)")
    parser.add_argument(
        "--list-params",
        action="store_true",
        help="print every parameter of the --graph's nodes with its default, as a --params "
        "file to copy from, and exit",
    )
    parser.add_argument("--record", type=Path, help="write the run to this MCAP file")
    parser.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: deterministic, the sim waits for each command (default); "
        "realtime: paced by the wall clock",
    )
    parser.add_argument(
        "--single-process", action="store_true", help="run every node in this one process"
    )
    parser.add_argument(
        "--layout",
        choices=LAYOUTS,
        help="processes: nodes = one per node; controllers = the sim bridge and the recorder "
        "each in their own, the four walking controllers together in one (fewest DDS "
        "deliveries; a crash restarts all four); single = --single-process (default: "
        "controllers for the walking graph in realtime, else nodes)",
    )
    parser.add_argument(
        "--graph",
        choices=sorted(GRAPHS),
        default="walk",
        help="which controllers to start: walk = estimator, gait, swing and stance MPC; "
        "stand = the standing controller alone (default: %(default)s)",
    )
    parser.add_argument("--params", type=Path, help="ROS 2 params YAML to override node defaults")
    parser.add_argument("--summary-json", type=Path, help="also write the summary as JSON here")
    parser.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: one per run)")
    parser.add_argument("--log-dir", type=Path, help="where node logs go (default: a temp dir)")
    parser.add_argument(
        "--observer-nice",
        type=int,
        choices=range(0, 20),
        metavar="N",
        help="niceness 0..19 of the launcher's counting monitor with one process per node; it "
        "only listens, so a high value lets the control chain go first "
        f"(default: {LOCKSTEP_OBSERVER_NICENESS} in lockstep, 0 in realtime)",
    )
    parser.add_argument(
        "--cpu-wakeup-latency",
        type=_option_type(parse_latency_us, "--cpu-wakeup-latency"),
        default=AUTO_WAKEUP_LATENCY,
        metavar="US|off",
        help="hold a PM QoS request (/dev/cpu_dma_latency, needs root) for at most US µs of CPU "
        "wake-up latency while the run lasts, so idle cores poll instead of sleeping and the "
        f"nodes' code stays in cache (default: {REALTIME_WAKEUP_LATENCY_US} in realtime, off in "
        "lockstep; see solo_sim_bridge/cpu_wakeup.py)",
    )
    parser.add_argument(
        "--realtime-priority",
        type=_option_type(parse_priority, "--realtime-priority"),
        default=AUTO_PRIORITY,
        metavar="PRIO|off",
        help="run every thread of the sim bridge's and the controllers' processes under "
        "SCHED_FIFO at this priority (1-99, needs root or CAP_SYS_NICE), so a controller that "
        "wakes for its tick never waits behind the recorder or the launcher (default: "
        f"{REALTIME_FIFO_PRIORITY} in realtime, off in lockstep; see "
        "solo_sim_bridge/realtime_priority.py)",
    )
    parser.add_argument(
        "--realtime-period",
        type=_option_type(parse_period, "--realtime-period"),
        default=None,
        metavar="S|auto",
        help="s per control tick in realtime (a whole number of the sim's 1 ms steps); auto "
        "times the controllers' cores on this machine for a moment and takes the shortest tick "
        "of 6 or 8 ms it keeps (default: auto; a --params sim_bridge control_period "
        "wins; see solo_sim_bridge/realtime_period.py)",
    )
    parser.add_argument(
        "--rss-settle",
        type=float,
        default=SETTLE_S,
        help="s wall after which each process's memory should be flat: the summary's RSS "
        "growth is measured from then (default: %(default)s)",
    )
    return parser


def _option_type(parse: Callable[[str], Any], option: str) -> Callable[[str], Any]:
    """An argparse ``type`` from a parser that raises ``ValueError`` naming ``option``: the
    message becomes the usage error. Argparse names the option itself ("argument --x: ..."),
    so the parser's own leading name is dropped."""

    def convert(text: str) -> Any:
        try:
            return parse(text)
        except ValueError as exc:
            message = str(exc)
            for prefix in (f"{option}: ", f"{option} "):
                message = message.removeprefix(prefix)
            raise argparse.ArgumentTypeError(message) from None

    return convert


def priority_request(args: argparse.Namespace) -> int | None:
    """``SCHED_FIFO`` priority of the control loop's processes for this run, or None:
    ``--realtime-priority``, or by default :data:`REALTIME_FIFO_PRIORITY` in realtime and
    nothing in lockstep (whose results never depend on timing)."""
    if args.realtime_priority is AUTO_PRIORITY:
        return REALTIME_FIFO_PRIORITY if args.mode == "realtime" else None
    return args.realtime_priority


def wakeup_latency_request(args: argparse.Namespace) -> int | None:
    """µs of CPU wake-up latency to hold for this run, or None: ``--cpu-wakeup-latency``, or by
    default :data:`REALTIME_WAKEUP_LATENCY_US` in realtime and nothing in lockstep."""
    if args.cpu_wakeup_latency is AUTO_WAKEUP_LATENCY:
        return REALTIME_WAKEUP_LATENCY_US if args.mode == "realtime" else None
    return args.cpu_wakeup_latency


def realtime_period(args: argparse.Namespace, user_params: dict[str, dict[str, Any]]) -> dict:
    """The realtime tick of this run and where it came from: ``{"period_s", "source",
    "core_cost_us"}``. A ``--params`` sim_bridge control_period wins, then
    ``--realtime-period S``; else the walking graph's is measured here (``auto``,
    :mod:`solo_sim_bridge.realtime_period`) and the standing controller's is the default."""

    def chosen(period_s: float, source: str, core_cost_us: float | None = None) -> dict:
        return {"period_s": period_s, "source": source, "core_cost_us": core_cost_us}

    given = user_params.get(topics.SIM_BRIDGE_NODE, {}).get("control_period")
    if given is not None:
        return chosen(given, "--params")
    if args.realtime_period is not None:
        return chosen(args.realtime_period, "--realtime-period")
    if args.graph != "walk":
        return chosen(REALTIME_CONTROL_PERIOD_S, "default")
    cost = core_cost_us()
    return chosen(period_for(cost), "auto", round(cost, 1))


def run(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.list_params:
        print(list_parameters(args.graph), end="")
        return EXIT_OK
    if args.scenario is None:
        parser.error("--scenario is required (or --list-params)")
    if not 0 <= args.rss_settle < float("inf"):
        parser.error(f"--rss-settle must be a finite number >= 0, got {args.rss_settle}")
    try:
        args.layout = resolve_layout(args)
    except ValueError as exc:
        parser.error(str(exc))
    args.single_process = args.layout == "single"
    if args.realtime_period is not None and args.mode != "realtime":
        parser.error("--realtime-period applies to --mode realtime (lockstep waits for commands)")
    try:
        scenario = load_scenario(args.scenario)
        user_params = load_user_params(args.params)
    except (ScenarioError, ValueError, OSError) as exc:
        print(f"solo-launch: {exc}", file=sys.stderr)
        return 2
    period = realtime_period(args, user_params) if args.mode == "realtime" else None
    if period and period["core_cost_us"] is not None and beyond_sizing(period["core_cost_us"]):
        print(
            f"solo-launch: warning: {slow_machine_warning(period['core_cost_us'])}", file=sys.stderr
        )
    configure_local_dds(domain_id=args.domain_id)
    # Every override in the params file is meant for its node: a name it lacks is a typo.
    os.environ[STRICT_PARAMETERS_VARIABLE] = "1"
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix="solo-launch-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    summary_path = log_dir / "bridge_summary.json"
    with contextlib.suppress(FileNotFoundError):
        summary_path.unlink()
    try:
        params = node_parameters(
            args.graph,
            args.scenario.resolve(),
            args.mode,
            summary_path,
            user_params,
            scenario_gait=scenario.gait,
            observers=_observers(args),
            realtime_period_s=period["period_s"] if period else REALTIME_CONTROL_PERIOD_S,
        )
    except ValueError as exc:
        print(f"solo-launch: {exc}", file=sys.stderr)
        return 2
    params_file = log_dir / "params.yaml"
    write_params_file(params, params_file)
    if args.record:
        args.record.parent.mkdir(parents=True, exist_ok=True)
    runner = _run_single if args.single_process else _run_multi
    resources = ResourceMonitor(settle_s=args.rss_settle)
    fifo = FifoScheduling(priority_request(args))
    with cpu_wakeup_latency(wakeup_latency_request(args)) as wakeup:
        if wakeup.requested_us is not None and not wakeup.held:
            print(f"solo-launch: CPU wake-up latency not held ({wakeup.detail})", file=sys.stderr)
        status, node_info, counts = runner(
            args, scenario, params, params_file, log_dir, resources, fifo
        )
    priority = fifo.summary()
    if priority["requested"] is not None and not priority["held"]:
        print(f"solo-launch: realtime priority not held ({priority['detail']})", file=sys.stderr)
    bridge = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    if status == "completed" and not bridge:
        status = "error: the sim bridge ended without a summary"
    if bridge.get("startup_failed"):
        status = "error: the controllers never answered the first tick"
    summary = {
        "scenario": str(args.scenario),
        "mode": args.mode,
        "single_process": bool(args.single_process),
        "layout": args.layout,
        "graph": args.graph,
        "domain_id": int(os.environ["ROS_DOMAIN_ID"]),
        "record": _recordings(args.record) if args.record else None,
        "log_dir": str(log_dir),
        "status": status,
        "bridge": bridge,
        "topic_counts": counts,
        "nodes": node_info,
        "resources": resources.summary(),
        "cpu_wakeup_latency": wakeup.as_dict(),
        "realtime_priority": priority,
        "realtime_period": period,
    }
    print(format_summary(summary))
    if args.summary_json:
        args.summary_json.write_text(json.dumps(summary, indent=2))
    if status == "completed":
        return EXIT_OK
    return EXIT_INTERRUPTED if status == "interrupted" else EXIT_ERROR


MONITOR_NODE = "launch_monitor"  # the launcher's own counting subscriber (multi-process)
# s wall the launcher gives its own nodes' DDS teardown (destroy_node, rclpy shutdown) once a
# run is over. Round 20: after a completed 2 s stand run, with every node process gone and the
# recording whole, the launcher hung for good in the monitor's destroy_node, Fast DDS 2.14's
# DataWriterImpl destructor waiting in ResourceEvent::unregister_timer for its event thread
# (1 of 32 runs, two launches at a time). A teardown takes well under a second.
DDS_TEARDOWN_S = 10.0
dds_teardown_hung = threading.Event()  # set when a teardown did not finish: main() exits hard


def finish_dds(nodes: list[Any], timeout_s: float | None = None) -> bool:
    """Destroy ``nodes`` and shut rclpy down in a daemon thread, giving up after ``timeout_s``
    (default :data:`DDS_TEARDOWN_S`): a middleware that deadlocks there must not keep a finished
    run from writing its summary and exiting. Returns False (and sets
    :data:`dds_teardown_hung`, which makes :func:`main` leave with ``os._exit``) when it gave
    up; an exception in the teardown counts as finished (the thread prints it)."""
    import rclpy

    def teardown() -> None:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()

    thread = threading.Thread(target=teardown, name="dds-teardown", daemon=True)
    thread.start()
    thread.join(DDS_TEARDOWN_S if timeout_s is None else timeout_s)
    if not thread.is_alive():
        return True
    dds_teardown_hung.set()
    print(
        "solo-launch: the middleware's teardown did not finish (a Fast DDS 2.14 deadlock); "
        "the run's results stand, exiting without it",
        file=sys.stderr,
    )
    return False


def _observers(args: argparse.Namespace) -> tuple[str, ...]:
    """Nodes that only listen, which the bridge waits for before tick 0 (nothing is missed)."""
    if args.single_process:
        return (topics.RECORDER_NODE,)
    return (MONITOR_NODE, topics.RECORDER_NODE) if args.record else (MONITOR_NODE,)


def _recordings(path: Path) -> str:
    files = [str(path)]
    n = 1
    while numbered_recording(path, n).exists():
        files.append(str(numbered_recording(path, n)))
        n += 1
    return ", ".join(files)


def numbered_recording(path: Path, incarnation: int) -> Path:
    """The file of the ``incarnation``-th recorder of a run: ``run.mcap``, ``run.1.mcap``..."""
    return path if incarnation == 0 else path.with_name(f"{path.stem}.{incarnation}{path.suffix}")


def _make_recorder(args: argparse.Namespace, **kw: Any) -> Any:
    from solo_sim_bridge.recorder import RecorderNode

    kw.setdefault("path", str(args.record) if args.record else "")
    return RecorderNode(**kw)


def _overrides(values: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in values.items()]


def _spin_for(executor: Any, seconds: float) -> None:
    end = time.monotonic() + seconds
    while (remaining := end - time.monotonic()) > 0.0:
        spin_some(executor, min(POLL_S, remaining))


class _RefusedParameters(Exception):
    """A node of the single process refused a parameter value (the status line says which)."""


def _build(spec: Any, params: dict[str, dict[str, Any]]) -> Any:
    """Node ``spec`` of the single process with its ``--params``; a value it refuses (out of
    range, of the wrong type) ends the run with the node's name and the reason."""
    try:
        return spec.factory(parameter_overrides=_overrides(params[spec.name]))
    except REFUSED_PARAMETER_ERRORS as exc:
        raise _RefusedParameters(f"node {spec.name}: {exc}") from exc


def _run_single(
    args: argparse.Namespace,
    scenario: Scenario,
    params: dict[str, dict[str, Any]],
    params_file: Path,
    log_dir: Path,
    resources: ResourceMonitor,
    fifo: FifoScheduling,
) -> tuple[str, dict, dict]:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from solo_msgs_py.spinning import freeze_startup_heap, make_executor

    rclpy.init()
    nodes: list[Any] = []
    recorder = None
    bridge = None
    status = "completed"
    try:
        recorder = _make_recorder(args, raw=True)  # every writer is in this process
        nodes.append(recorder)
        for spec in graph_nodes(args.graph):
            nodes.append(_build(spec, params))
            reject_undeclared_parameters(nodes[-1])
        bridge = _build(BRIDGE, params)
        nodes.append(bridge)
        reject_undeclared_parameters(bridge)
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        me = {"graph (single process)": os.getpid()}
        freeze_startup_heap()
        while rclpy.ok() and not bridge.done:
            spin_some(executor, POLL_S, until=bridge.finished)
            resources.poll(me)
            fifo.apply(me)  # the whole graph is in this process
        if not bridge.done:
            status = "interrupted"
        _spin_for(executor, DRAIN_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        status = "interrupted"
    except _RefusedParameters as exc:
        status = f"error: {exc}"
    except Exception as exc:  # noqa: BLE001 - reported in the summary, not a traceback
        status = f"error: {type(exc).__name__}: {exc}"
    finally:
        counts = dict(recorder.counts) if recorder is not None else {}
        if recorder is not None:
            recorder.close()
        if bridge is not None:
            bridge._finish()  # writes the summary even when interrupted
        finish_dds(nodes)
    return status, {}, counts


def _run_multi(
    args: argparse.Namespace,
    scenario: Scenario,
    params: dict[str, dict[str, Any]],
    params_file: Path,
    log_dir: Path,
    resources: ResourceMonitor,
    fifo: FifoScheduling,
) -> tuple[str, dict, dict]:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init()
    children: list[Child] = []
    faults: list[dict[str, Any]] = []
    monitor_node = None
    status = "completed"
    info: dict[str, dict[str, Any]] = {}
    monitor = None
    for stale in log_dir.glob(recorder_status_path(log_dir, "*").name):
        stale.unlink()  # a log directory used before: its counts are not this run's
    try:
        # The launcher's monitor gives the sim time for the fault list and, when nothing
        # records, the summary's counts. With a recorder process that process's status files
        # give the counts, so the monitor reads only the clock: eleven deliveries per tick fewer.
        watched = (topics.CLOCK,) if args.record else topics.ALL_TOPICS
        monitor = MonitorThread(
            functools.partial(
                _make_recorder, args, path="", node_name=MONITOR_NODE, topic_specs=watched
            ),
            observer_niceness(args),
        )
        monitor_node = monitor.node
        specs = process_specs(args.graph, args.layout) + ((RECORDER,) if args.record else ())

        def extra_args(spec: NodeSpec, incarnation: int) -> tuple[str, ...]:
            if spec is not RECORDER:
                return ()
            return (
                "-p",
                f"path:={numbered_recording(args.record.resolve(), incarnation)}",
                "-p",
                f"status_path:={recorder_status_path(log_dir, incarnation)}",
                # The CDR bytes as received (solo_sim_bridge.recorder: raw and healed): 40 % of
                # the recorder's CPU, in a layout where the processes share two cores.
                "-p",
                "raw:=true",
            )

        supervisor = Supervisor(specs, params_file, log_dir, monitor_node, extra_args)
        bridge = Child(BRIDGE, params_file, log_dir)
        children = supervisor.children
        stall = ClockStallWatch()
        while rclpy.ok():
            time.sleep(POLL_S)
            if bridge.poll() is not None:
                break
            stamp_ns = monitor_node.latest_stamp_ns
            still_s = stall.update(stamp_ns, time.monotonic())
            if still_s is not None:
                status = (
                    f"error: the sim bridge stopped stepping: sim time stood at "
                    f"{stamp_ns / 1e9:.3f} s for {still_s:.0f} s of wall time while its process "
                    f"was alive (hung in a DDS call?); stopped. Its log: {bridge.log_path}"
                )
                sys.stderr.write(f"solo-launch: {status}\n")
                # Its thread never gets back to a signal handler: SIGINT and SIGTERM would
                # only cost Child.stop's two grace periods.
                with contextlib.suppress(ProcessLookupError):
                    bridge.process.kill()
                break
            resources.poll(
                {"launcher": os.getpid(), BRIDGE.name: bridge.process.pid}
                | {child.spec.name: child.process.pid for child in supervisor.children}
            )
            fifo.apply(
                {BRIDGE.name: bridge.process.pid}
                | {
                    child.spec.name: child.process.pid
                    for child in supervisor.children
                    if child.spec is not RECORDER
                }
            )
            if args.record:
                supervisor.stop_deaf_recorder()
            supervisor.stop_mute_nodes()
            failure = supervisor.check()
            if failure:
                status = f"error: {failure}"
                break
        else:
            status = "interrupted"
        children = [*supervisor.children, *supervisor.retired, bridge]
        faults = supervisor.faults
        if status == "completed" and bridge.poll() == CONFIG_ERROR_EXIT:
            status = f"error: {_config_error(bridge.log_path, BRIDGE.name)}"
        elif status == "completed" and bridge.poll() not in (0, None):
            status = f"error: the sim bridge exited with {bridge.poll()}"
        monitor.drain(lambda: recorder_caught_up(log_dir, monitor_node.latest_stamp_ns))
    except (KeyboardInterrupt, ExternalShutdownException):
        status = "interrupted"
    finally:
        if monitor is not None:
            monitor.stop()
        counts = dict(monitor_node.counts) if monitor_node is not None else {}
        for child in children:
            code = child.stop()
            info[child.spec.name] = {
                "exit_code": code,
                "errors": child.errors,
                "warnings": child.warnings,
                "log": str(child.log_path),
            }
        if faults:
            info["faults"] = faults
        if monitor_node is not None:
            monitor_node.close()
        finish_dds([monitor_node] if monitor_node is not None else [])
    if args.record:
        counts = recorded_counts(log_dir) or counts
    return status, info, counts


def _config_error(log_path: Path, name: str) -> str:
    """The reason node process ``name`` gave for rejecting its parameters: the last line of
    its log that names an unknown parameter or a refused value, else where its log is."""
    with contextlib.suppress(OSError):
        for line in reversed(log_path.read_text().splitlines()):
            if "unknown parameter" in line:
                return line.split("]: ", 1)[-1]
            if CONFIG_ERROR_MARK in line:
                return f"node {name}: {line.split(CONFIG_ERROR_MARK, 1)[1].strip()}"
    return f"node {name} rejected its parameters (see {log_path})"


def recorder_status_path(log_dir: Path, incarnation: int | str) -> Path:
    """The status file of the ``incarnation``-th recorder process of a run."""
    return log_dir / f"{topics.RECORDER_NODE}.{incarnation}.status.json"


def read_recorder_status(path: Path) -> dict[str, Any] | None:
    """One recorder status (``counts``, ``latest_stamp_ns``); None if missing or unreadable."""
    try:
        status = json.loads(path.read_text())
        return status if isinstance(status.get("counts"), dict) else None
    except (OSError, ValueError, AttributeError):
        return None


def recorder_statuses(log_dir: Path) -> list[dict[str, Any]]:
    """The readable statuses of a run's recorder processes, in incarnation order."""
    statuses, incarnation = [], 0
    while (path := recorder_status_path(log_dir, incarnation)).exists():
        if (status := read_recorder_status(path)) is not None:
            statuses.append(status)
        incarnation += 1
    return statuses


def recorder_caught_up(log_dir: Path, latest_stamp_ns: int | None) -> bool:
    """True when the newest recorder status has seen the clock up to ``latest_stamp_ns`` (or
    there is no recorder status at all: nothing to wait for)."""
    statuses = recorder_statuses(log_dir)
    if not statuses or latest_stamp_ns is None:
        return True
    stamp = statuses[-1].get("latest_stamp_ns")
    return stamp is not None and stamp >= latest_stamp_ns


def recorded_counts(log_dir: Path) -> dict[str, int]:
    """Messages per topic the recorder processes of a run wrote, summed over restarts (a killed
    one's last status is at most one flush interval old; a restarted one's file begins with the
    writers' history, which may repeat what the killed one wrote); empty when there is none."""
    total: dict[str, int] = {}
    for status in recorder_statuses(log_dir):
        for topic, n in status["counts"].items():
            total[topic] = total.get(topic, 0) + int(n)
    return total


def observer_niceness(args: argparse.Namespace) -> int:
    """Niceness of the observers: ``--observer-nice``, else by mode (see the constant)."""
    if args.observer_nice is not None:
        return int(args.observer_nice)
    return LOCKSTEP_OBSERVER_NICENESS if args.mode == "lockstep" else 0


class MonitorThread:
    """Makes and spins the launcher's counting monitor in a thread of its own, at ``niceness``.

    Linux keeps a nice value per thread and a new thread inherits its creator's, so the monitor
    node is made in this thread after lowering it: the middleware threads its participant starts
    are low priority too. The main thread, which starts (and restarts) the node processes, keeps
    its priority, and so do they.
    """

    def __init__(self, make_node: Callable[[], Any], niceness: int, context: Any = None) -> None:
        self._make_node, self._niceness, self._context = make_node, niceness, context
        self._stop, self._ready = threading.Event(), threading.Event()
        self._error: BaseException | None = None
        self.node: Any = None
        self._thread = threading.Thread(target=self._run, name="launch-monitor", daemon=True)
        self._thread.start()
        self._ready.wait()
        if self._error is not None:
            raise self._error

    def _run(self) -> None:
        import rclpy
        from rclpy.executors import ExternalShutdownException

        from solo_msgs_py.spinning import make_executor

        try:
            if self._niceness:
                tid = threading.get_native_id()
                current = os.getpriority(os.PRIO_PROCESS, tid)
                os.setpriority(os.PRIO_PROCESS, tid, min(current + self._niceness, 19))
            self.node = self._make_node()
            executor = make_executor(self._context)
            executor.add_node(self.node)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the launcher's thread
            self._error = exc
            return
        finally:
            self._ready.set()
        with contextlib.suppress(ExternalShutdownException):
            while rclpy.ok(context=self._context) and not self._stop.is_set():
                spin_some(executor, POLL_S)

    def drain(self, caught_up: Callable[[], bool] = lambda: True) -> None:
        """After the run: wait ``DRAIN_S``, then until no message came for ``DRAIN_QUIET_S``
        and ``caught_up()`` (a low-priority observer may still be working through its queue),
        at most ``DRAIN_MAX_S``."""
        start = time.monotonic()
        total, quiet_since = sum(self.node.counts.values()), start
        while (now := time.monotonic()) - start < DRAIN_MAX_S and self._thread.is_alive():
            time.sleep(POLL_S)
            latest = sum(self.node.counts.values())
            if latest != total:
                total, quiet_since = latest, now
            elif now - start >= DRAIN_S and now - quiet_since >= DRAIN_QUIET_S and caught_up():
                return

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)


class ClockStallWatch:
    """Tells when the sim bridge, still alive, stopped stepping: its clock has advanced (the
    run was going) and then showed the same stamp for ``stall_s`` s of wall time.

    Seen once, on a machine four times slower than usual: after a controller process was
    SIGKILLed, Fast DDS 2.14's shared-memory transport deadlocked the bridge inside a publish
    (``SharedMemManager::Port::regenerate_port`` waiting on a lock for good; eProsima/Fast-DDS
    issue 6485), and the run never ended: SIGINT and SIGTERM reach the bridge's handlers but
    its only thread never returns to them. With this the launcher ends the run with an error
    that says so and SIGKILLs the bridge.
    """

    def __init__(self, stall_s: float = BRIDGE_STALL_S) -> None:
        self.stall_s = stall_s
        self._last: int | None = None
        self._since = 0.0  # time.monotonic() when the clock last changed
        # The clock has moved once: before, the bridge may wait long for its first command.
        self._started = False

    def update(self, stamp_ns: int | None, now: float) -> float | None:
        """Feed the latest clock stamp [ns] heard at ``now`` [s, monotonic]; returns for how
        long [s] the clock has stood still when that is a stall, else None."""
        if stamp_ns is None:
            return None
        if stamp_ns != self._last:
            self._started = self._last is not None
            self._last, self._since = stamp_ns, now
            return None
        if not self._started:
            return None
        still = now - self._since
        return still if still >= self.stall_s else None


class Supervisor:
    """Watches the controller processes and restarts one that died (crash or kill).

    Like launch_ros ``respawn``: a dead node is restarted after a back-off that grows with each
    restart of that node, at most ``RESPAWN_LIMIT`` times. Meanwhile the sim bridge's watchdog
    damps the joints, as a hardware driver would. Every fault and recovery is listed in
    ``faults`` for the run's summary. A process that is alive but not heard is stopped and
    restarted the same way: a recorder that hears no clock (:meth:`stop_deaf_recorder`), a
    restarted controller whose output nobody hears (:meth:`stop_mute_nodes`).
    """

    def __init__(
        self,
        specs: tuple[NodeSpec, ...],
        params_file: Path,
        log_dir: Path,
        recorder: Any,
        extra_args: Callable[[NodeSpec, int], tuple[str, ...]] = lambda spec, n: (),
    ) -> None:
        self._params_file, self._log_dir, self._recorder = params_file, log_dir, recorder
        self._extra_args = extra_args
        self.children: list[Child] = [self._start(spec, 0) for spec in specs]
        self.retired: list[Child] = []
        self.faults: list[dict[str, Any]] = []
        self._restarts: dict[str, int] = {spec.name: 0 for spec in specs}
        self._deaf: dict[int, str] = {}  # pid -> why it was stopped
        # recorder pid -> (the clock stamp its status showed, time.monotonic() it first did)
        self._recorder_progress: dict[int, tuple[int, float]] = {}
        self._next_deaf_check = 0.0  # s monotonic: status files change once per flush only
        self._next_mute_check = 0.0
        self._kill_at: dict[int, float] = {}  # pid -> when a stopped one gets SIGKILL
        self._pending: dict[str, tuple[float, NodeSpec]] = {}  # name -> (restart at, spec)

    def _start(self, spec: NodeSpec, incarnation: int) -> Child:
        return Child(
            spec,
            self._params_file,
            self._log_dir,
            incarnation,
            self._extra_args(spec, incarnation),
        )

    def stop_deaf_recorder(self) -> None:
        """Stop (SIGINT: the file is closed properly) a recorder process that hears no clock
        although the monitor does; :meth:`check` then restarts it like any dead node."""
        monitor_ns = getattr(self._recorder, "latest_stamp_ns", None)
        now = time.monotonic()
        if monitor_ns is None or now < self._next_deaf_check:
            return
        self._next_deaf_check = now + DEAF_CHECK_PERIOD_S
        live = {child.process.pid for child in self.children}
        for gone in [pid for pid in self._recorder_progress if pid not in live]:
            del self._recorder_progress[gone]  # a recorder that ended: nothing left to judge
        for child in self.children:
            if child.spec is not RECORDER or child.process.pid in self._deaf:
                continue
            if child.monitor_ns_at_start is None:
                child.monitor_ns_at_start = monitor_ns
            if child.poll() is not None or now - child.started_at < DEAF_GRACE_S:
                continue
            status = read_recorder_status(recorder_status_path(self._log_dir, child.incarnation))
            if status is None:
                continue  # no status yet
            heard = status.get("latest_stamp_ns")
            reference = heard if heard is not None else child.monitor_ns_at_start
            lag_s = (monitor_ns - reference) / 1e9
            if lag_s <= DEAF_SIM_LAG_S:
                continue
            if heard is not None:
                pid = child.process.pid
                seen, since = self._recorder_progress.get(pid, (None, now))
                if heard != seen:
                    self._recorder_progress[pid] = (heard, now)
                    continue  # behind, but its clock still moves: busy, not deaf
                if now - since < DEAF_STALL_S:
                    continue
            reason = (
                f"heard no clock for {lag_s:.1f} s of sim time while the launcher did "
                "(DDS never matched it with the sim bridge): restarted"
            )
            sys.stderr.write(f"solo-launch: recorder {reason}\n")
            self._stop_unheard(child, reason)

    def _stop_unheard(self, child: Child, reason: str) -> None:
        """SIGINT (a recorder closes its file) and note why; SIGKILL in :meth:`check` if the
        process is still there ``STOP_GRACE_S`` later."""
        self._deaf[child.process.pid] = reason
        self._kill_at[child.process.pid] = time.monotonic() + STOP_GRACE_S
        with contextlib.suppress(ProcessLookupError):
            child.process.send_signal(signal.SIGINT)

    def _heard_counts(self) -> dict[str, int]:
        """Messages per topic heard so far: the recorder processes' when one records (the
        monitor then reads only the clock), else the monitor's own counts."""
        if any(child.spec is RECORDER for child in (*self.children, *self.retired)):
            return recorded_counts(self._log_dir)
        return dict(getattr(self._recorder, "counts", {}))

    def stop_mute_nodes(self) -> None:
        """Stop (SIGINT) a restarted controller whose output nobody heard ``MUTE_GRACE_S``
        after it was up (spinning), while its inputs flowed and the clock went on;
        :meth:`check` then restarts it."""
        monitor_ns = getattr(self._recorder, "latest_stamp_ns", None)
        now = time.monotonic()
        unheard = [
            child
            for child in self.children
            if child.spec.output is not None
            and child.incarnation > 0
            and child.up_at is not None
            and not child.heard
        ]
        if monitor_ns is None or not unheard or now < self._next_mute_check:
            return
        self._next_mute_check = now + DEAF_CHECK_PERIOD_S
        counts = self._heard_counts()
        for child in unheard:
            assert child.spec.output is not None
            watched = [absolute_topic(t.name) for t in (child.spec.output, *child.spec.inputs)]
            if child.monitor_ns_at_start is None:  # first look since it was up
                child.monitor_ns_at_start = monitor_ns
                child.counts_at_start = {topic: counts.get(topic, 0) for topic in watched}
                continue
            grew = {topic: counts.get(topic, 0) > child.counts_at_start[topic] for topic in watched}
            output = watched[0]
            if grew[output]:
                child.heard = True
                continue
            lag_s = (monitor_ns - child.monitor_ns_at_start) / 1e9
            if (
                child.poll() is not None
                or child.process.pid in self._deaf
                or now - child.up_at < MUTE_GRACE_S
                or lag_s <= MUTE_SIM_LAG_S
                or not all(grew[topic] for topic in watched[1:])  # waiting on another node
            ):
                continue
            reason = (
                f"nothing heard on {child.spec.output.name} {now - child.up_at:.1f} s after "
                f"it was up again while its inputs flowed and the clock went on {lag_s:.1f} s "
                "(DDS never matched it with the graph): restarted"
            )
            sys.stderr.write(f"solo-launch: node {child.spec.name} {reason}\n")
            self._stop_unheard(child, reason)

    def _sim_time(self) -> float | None:
        stamp = getattr(self._recorder, "latest_stamp_ns", None)
        return None if stamp is None else stamp / 1e9

    def check(self) -> str | None:
        """Reap dead children and restart due ones; a message when the run must stop."""
        now = time.monotonic()
        for child in list(self.children):
            code = child.poll()
            if code is None:
                if now >= self._kill_at.get(child.process.pid, float("inf")):
                    with contextlib.suppress(ProcessLookupError):
                        child.process.kill()  # stopped as unheard, but ignored SIGINT
                continue
            self._kill_at.pop(child.process.pid, None)
            name = child.spec.name
            self.children.remove(child)
            self.retired.append(child)
            n = self._restarts.setdefault(name, 0)
            fault = {
                "node": name,
                "exit_code": code,
                "sim_time_s": self._sim_time(),
                "restart": n + 1 if n < RESPAWN_LIMIT else None,
            }
            if child.process.pid in self._deaf:
                fault["reason"] = self._deaf.pop(child.process.pid)
            self.faults.append(fault)
            if code == CONFIG_ERROR_EXIT:  # it would fail the same way again
                fault["restart"] = None
                return _config_error(child.log_path, name)
            if n >= RESPAWN_LIMIT:
                return f"node {name} died {n + 1} times (exit {code}); giving up"
            delay = RESPAWN_BACKOFF_S[min(n, len(RESPAWN_BACKOFF_S) - 1)]
            sys.stderr.write(
                f"solo-launch: node {name} exited with {code}; restarting in {delay:.1f} s "
                f"(restart {n + 1} of {RESPAWN_LIMIT}, log {child.log_path})\n"
            )
            self._pending[name] = (now + delay, child.spec)
        for name, (due, spec) in list(self._pending.items()):
            if now >= due:
                del self._pending[name]
                self._restarts[name] += 1
                n = self._restarts[name]
                self.children.append(self._start(spec, n))
                self.faults.append(
                    {"node": name, "restarted": True, "sim_time_s": self._sim_time()}
                )
        return None


def main(argv: list[str] | None = None) -> None:
    code = run(argv)
    if dds_teardown_hung.is_set():
        # The interpreter's exit would wait on the middleware that hung: leave at once, with
        # the run's own exit code (the summary and the recording are written by now).
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    main()
