"""What rclpy alone costs per control tick with the walking graph's topics:
``python -m solo_sim_bridge.bench_floor [--ticks 1500] [--repetitions 3] [--json]``.

The same nodes, topics, message types and sizes, QoS and subscriptions as ``solo-launch --graph
walk --single-process`` (the bridge's five sensor topics, estimate, plan, swing torques, stance
forces and commands, ``/clock`` to every node, and a recorder), in one ``EventsExecutor``, in
lockstep, but every node only re-publishes a pre-built message once its inputs of the tick are
in: no simulation, no control, no conversion. The gait stage publishes every ``--plan-every``
ticks (3, as the gait node's plan_period under solo-launch in lockstep). The time per tick is
the floor under the real graph's tick; the difference is the project's own Python. Three
recorder variants: typed subscriptions re-serialised (the multi-process recorder), raw (the
single-process one), none.
The last stdout line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

from solo_msgs_py.local_dds import configure_local_dds, pick_domain_id
from solo_sim_bridge.bench_graph import ticks_per_plan

RECORDERS = ("typed", "raw", "none")
SETTLE_S = 1.0  # s wall of discovery before the first tick
CONTROL_PERIOD_NS = 2_000_000
# Ticks per gait plan, as under solo-launch in lockstep (LOCKSTEP_PLAN_PERIOD_S): 3
PLAN_EVERY_TICKS = ticks_per_plan(CONTROL_PERIOD_NS * 1e-9)


def _graph(context, recorder: str, ticks: int, plan_every: int = PLAN_EVERY_TICKS):
    """The bare graph's nodes; the last one is the bridge (built last, like in solo-launch)."""
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message
    from rclpy.task import Future
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    from solo_msgs_py import topics
    from solo_msgs_py.definitions import message_class
    from solo_msgs_py.gait_plan import gait_plan_labels
    from solo_msgs_py.qos import CLOCK_QOS, CONTROL_QOS, RECORDER_QOS, offered, with_history
    from solo_msgs_py.robot import FOOT_NAMES, JOINT_NAMES

    def joint_state(names, fields=("position", "velocity", "effort")) -> JointState:
        msg = JointState(name=list(names))
        for field in fields:
            setattr(msg, field, [0.1] * len(names))
        return msg

    sim_time = [Parameter("use_sim_time", value=True)]

    class Stage(Node):
        """Publishes ``output`` once every input of one tick has arrived: the sample of that
        stamp, or for an input in ``held`` (the plan) the newest one due by then. With
        ``every`` > 1 only on every ``every``-th tick (the gait node's plan_period)."""

        def __init__(self, name, inputs, publishes, every=1, held=()):
            super().__init__(name, context=context, parameter_overrides=sim_time)
            self.inputs, self.latest, self.fired = tuple(t for t, _ in inputs), {}, None
            self.every, self.held = every, set(held)
            self.outputs = [
                (self.create_publisher(type(m), t, offered(CONTROL_QOS)), m) for t, m in publishes
            ]
            for topic, msg_type in inputs:
                self.create_subscription(
                    msg_type, topic, lambda m, t=topic: self.on_input(t, m), CONTROL_QOS
                )

        def needed(self, topic, stamp):
            """The stamp of ``topic``'s sample tick ``stamp`` takes."""
            if topic not in self.held:
                return stamp
            return stamp - stamp % (plan_every * CONTROL_PERIOD_NS)

        def on_input(self, topic, msg):
            header = msg.header.stamp
            self.latest[topic] = header.sec * 10**9 + header.nanosec  # ns: the plan grid's
            stamp = self.latest.get(self.inputs[0])
            if stamp is None or stamp == self.fired:
                return
            if all(self.latest.get(t) == self.needed(t, stamp) for t in self.inputs):
                self.fired = stamp
                if (stamp // CONTROL_PERIOD_NS) % self.every:
                    return
                for pub, out in self.outputs:
                    out.header.stamp = msg.header.stamp
                    pub.publish(out)

    class Bridge(Node):
        def __init__(self, ticks):
            super().__init__("bench_bridge", context=context)
            self.ticks, self.tick, self.done = ticks, 0, False
            self.finished = Future()
            out_qos = offered(CONTROL_QOS)  # as the graph's publishers
            self.pubs = [
                (self.create_publisher(Imu, topics.IMU.name, out_qos), Imu()),
                (
                    self.create_publisher(JointState, topics.FOOT_CONTACTS.name, out_qos),
                    joint_state(FOOT_NAMES, ("effort",)),
                ),
                (
                    self.create_publisher(Odometry, topics.GROUND_TRUTH.name, out_qos),
                    Odometry(),
                ),
                (
                    self.create_publisher(JointState, topics.JOINT_STATES.name, out_qos),
                    joint_state(JOINT_NAMES),
                ),
            ]
            self.clock = self.create_publisher(Clock, topics.CLOCK.name, offered(CLOCK_QOS))
            self.create_subscription(
                JointState, topics.JOINT_COMMANDS.name, self.on_command, CONTROL_QOS
            )

        def publish_tick(self):
            stamp_ns = self.tick * CONTROL_PERIOD_NS
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 10**9)
            self.clock.publish(clock)
            for pub, msg in self.pubs:
                msg.header.stamp = clock.clock
                pub.publish(msg)

        def on_command(self, msg):
            self.tick += 1
            if self.tick >= self.ticks:
                self.done = True
                self.finished.set_result(True)
            else:
                self.publish_tick()

    js, est, plan = topics.JOINT_STATES.name, topics.STATE_ESTIMATE.name, topics.GAIT_PLAN.name
    plan_msg = joint_state(gait_plan_labels(16), ("position",))
    nodes = [
        Stage(
            topics.ESTIMATOR_NODE,
            [(js, JointState), (topics.IMU.name, Imu)],
            [(est, Odometry())],
        ),
        Stage(topics.GAIT_NODE, [(est, Odometry)], [(plan, plan_msg)], every=plan_every),
        Stage(
            topics.SWING_NODE,
            [(js, JointState), (est, Odometry), (plan, JointState)],
            [(topics.SWING_TORQUES.name, joint_state(JOINT_NAMES[:6], ("effort",)))],
            held=(plan,),
        ),
        Stage(
            topics.STANCE_NODE,
            [
                (js, JointState),
                (est, Odometry),
                (plan, JointState),
                (topics.SWING_TORQUES.name, JointState),
            ],
            [
                (
                    topics.STANCE_FORCES.name,
                    joint_state([f"f{i}" for i in range(15)], ("position",)),
                ),
                (topics.JOINT_COMMANDS.name, joint_state(JOINT_NAMES, ("effort",))),
            ],
            held=(plan,),
        ),  # fmt: skip
    ]
    # The estimator also reads the plan (of the tick before), the gait node the joints.
    nodes[0].create_subscription(JointState, plan, lambda m: None, CONTROL_QOS)
    nodes[1].create_subscription(JointState, js, lambda m: None, CONTROL_QOS)
    if recorder != "none":
        rec = Node(topics.RECORDER_NODE, context=context)
        raw = recorder == "raw"
        for spec in topics.ALL_TOPICS:
            callback = len if raw else serialize_message  # what the real recorder does per message
            rec.create_subscription(
                message_class(spec.type_name),
                spec.name,
                callback,
                with_history(RECORDER_QOS),
                raw=raw,
            )
        nodes.append(rec)
    nodes.append(Bridge(ticks))
    return nodes


def measure(recorder: str, ticks: int, domain_id: int, plan_every: int = PLAN_EVERY_TICKS) -> float:
    """ms wall per lockstep tick of the bare graph (a plan every ``plan_every`` ticks)."""
    import rclpy
    from rclpy.context import Context

    from solo_msgs_py.spinning import make_executor, spin_some

    configure_local_dds(domain_id=domain_id)
    context = Context()
    rclpy.init(context=context)
    try:
        nodes = _graph(context, recorder, ticks, plan_every)
        bridge = nodes[-1]
        executor = make_executor(context=context)
        for node in nodes:
            executor.add_node(node)
        spin_some(executor, SETTLE_S)
        start = time.perf_counter()
        bridge.publish_tick()
        while not bridge.done:  # as the graph spins (solo_msgs_py.spinning)
            spin_some(executor, 1.0, until=bridge.finished)
        elapsed = time.perf_counter() - start
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        return elapsed / ticks * 1e3
    finally:
        context.try_shutdown()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m solo_sim_bridge.bench_floor",
        description="rclpy's own cost per tick with the walking graph's topics (no control).",
    )
    parser.add_argument("--ticks", type=int, default=1500, help="lockstep ticks per run")
    parser.add_argument("--repetitions", type=int, default=3, help="runs per recorder variant")
    parser.add_argument(
        "--recorder",
        choices=RECORDERS + ("all",),
        default="all",
        help="recorder variant to measure (default: all three)",
    )
    parser.add_argument(
        "--plan-every",
        type=int,
        default=PLAN_EVERY_TICKS,
        help=f"ticks per gait plan (default {PLAN_EVERY_TICKS}, as solo-launch in lockstep; "
        "1: a plan every tick, as before round 19)",
    )
    parser.add_argument("--json", action="store_true", help="print only the JSON line")
    args = parser.parse_args(argv)
    if args.ticks < 10 or args.repetitions < 1 or args.plan_every < 1:
        parser.error("--ticks must be >= 10, --repetitions and --plan-every >= 1")
    report: dict = {
        "ticks": args.ticks,
        "repetitions": args.repetitions,
        "plan_every_ticks": args.plan_every,
    }
    base = pick_domain_id(os.getpid())
    for i, recorder in enumerate(RECORDERS):
        if args.recorder not in ("all", recorder):
            continue
        runs = [
            measure(recorder, args.ticks, 1 + (base + 3 * k + i) % 100, args.plan_every)
            for k in range(args.repetitions)
        ]
        median = statistics.median(runs)
        report[f"recorder_{recorder}"] = {
            "tick_ms_median": round(median, 3),
            "tick_ms_runs": [round(r, 3) for r in runs],
            "max_real_time_factor": round(2.0 / median, 2),
        }
        if not args.json:
            print(
                f"recorder {recorder:5s}: {median:.3f} ms per 2 ms tick (runs "
                f"{', '.join(f'{r:.3f}' for r in runs)}): at most {2.0 / median:.2f}x real time"
            )
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
