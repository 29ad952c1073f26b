"""Every topic of the graph: name, message type, and what it carries.

Names are RELATIVE (no leading slash) so that namespaces and remapping work; with no namespace
they resolve to ``/name`` as ``CONTRACT.md`` requires.

Outside contract (CONTRACT.md, other tools read exactly these):

========================  =========================  ==========================================
topic                     type                       meaning
========================  =========================  ==========================================
``clock``                 rosgraph_msgs/Clock        sim time; every node runs with use_sim_time
``joint_states``          sensor_msgs/JointState     measured q, q̇, applied torque (joint order)
``imu``                   sensor_msgs/Imu            orientation (world), gyro and specific force
                                                     (body)
``sim/ground_truth``      nav_msgs/Odometry          true pose in world, twist in base_link
``sim/foot_contacts``     sensor_msgs/JointState     true normal force per foot in ``effort``
``cmd_vel``               geometry_msgs/Twist        desired vx, vy [m/s] heading frame, wz [rad/s]
``state_estimate``        nav_msgs/Odometry          estimated pose in odom, twist in base_link
``joint_commands``        sensor_msgs/JointState     motor torques in ``effort`` [Nm]
========================  =========================  ==========================================

Internal topics (this project's own design; all stamped with the sim time of the state they
were computed from):

``gait/plan`` (sensor_msgs/JointState used as a *labelled vector*)
    The gait scheduler's output for one control tick: per-leg phase, stance flag, progress,
    time to the next switch, the contact schedule over the MPC horizon, swing-foot references
    (position/velocity/acceleration, world frame) and footholds, the base velocity command, and
    each swing's base vertical curve (so a consumer can carry the references along the curve),
    and when the next plan is due (``next_plan_in``: with its ``plan_period``, 6 ms under
    ``solo-launch`` in lockstep, the gait node plans every 3rd 2 ms tick, and each plan serves
    the ticks until the next, carried forward). ``name`` holds one label per value and
    ``position`` the values, so a bag is self-describing;
    :mod:`solo_msgs_py.gait_plan` is the codec.
``swing/torques`` (sensor_msgs/JointState)
    Torques [Nm] of the legs in swing only: ``name`` lists just the joints it commands.
``stance/forces`` (sensor_msgs/JointState used as a labelled vector)
    The stance MPC's ground reaction forces [N, world frame] per foot and its solve status,
    and the tick's stance computation time [ms] in realtime (-1 in lockstep, which records
    nothing wall-clock: see :mod:`solo_mpc.node`). Published by the ``mpc`` controller only.

Which tick each node computes from: the joints (and, for the estimator, the IMU) of tick k; the
gait, swing and stance nodes take the state estimate, and the swing and stance nodes the gait
plan, of tick k-1 (the newest plan up to tick k-1 when the gait node plans every few ticks),
carried forward to tick k (:mod:`solo_msgs_py.extrapolate`), so that on every
tick the path from the sensors to the motors is sim bridge -> swing -> stance -> sim bridge while
the estimator and the gait node work on the same tick in parallel.

How torques become one stream: the stance node owns ``joint_commands``. For each tick it takes its
own torques for the legs in stance, the swing node's ``swing/torques`` for the legs in swing, and
the standing PD controller for any joint without a valid, current command (``stand`` gait, start-up,
or a missing input); the result is clamped to the torque limit and published once per tick.
"""

from __future__ import annotations

from typing import NamedTuple


class TopicSpec(NamedTuple):
    """One topic: relative name and ROS type name ``pkg/msg/Name``."""

    name: str
    type_name: str


CLOCK = TopicSpec("clock", "rosgraph_msgs/msg/Clock")
JOINT_STATES = TopicSpec("joint_states", "sensor_msgs/msg/JointState")
IMU = TopicSpec("imu", "sensor_msgs/msg/Imu")
GROUND_TRUTH = TopicSpec("sim/ground_truth", "nav_msgs/msg/Odometry")
FOOT_CONTACTS = TopicSpec("sim/foot_contacts", "sensor_msgs/msg/JointState")
CMD_VEL = TopicSpec("cmd_vel", "geometry_msgs/msg/Twist")
STATE_ESTIMATE = TopicSpec("state_estimate", "nav_msgs/msg/Odometry")
JOINT_COMMANDS = TopicSpec("joint_commands", "sensor_msgs/msg/JointState")

GAIT_PLAN = TopicSpec("gait/plan", "sensor_msgs/msg/JointState")
SWING_TORQUES = TopicSpec("swing/torques", "sensor_msgs/msg/JointState")
STANCE_FORCES = TopicSpec("stance/forces", "sensor_msgs/msg/JointState")

CONTRACT_TOPICS: tuple[TopicSpec, ...] = (
    CLOCK,
    JOINT_STATES,
    IMU,
    GROUND_TRUTH,
    FOOT_CONTACTS,
    CMD_VEL,
    STATE_ESTIMATE,
    JOINT_COMMANDS,
)
INTERNAL_TOPICS: tuple[TopicSpec, ...] = (GAIT_PLAN, SWING_TORQUES, STANCE_FORCES)
ALL_TOPICS: tuple[TopicSpec, ...] = CONTRACT_TOPICS + INTERNAL_TOPICS

# Frame ids (REP-103/105).
WORLD_FRAME = "world"
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"

# Node names (also the parameter-service prefixes, e.g. ``/gait_scheduler/set_parameters``).
SIM_BRIDGE_NODE = "sim_bridge"
GAIT_NODE = "gait_scheduler"
SWING_NODE = "swing_controller"
STANCE_NODE = "stance_controller"
ESTIMATOR_NODE = "state_estimator"
RECORDER_NODE = "recorder"


def topic_by_name(name: str) -> TopicSpec:
    """The spec of a topic given its relative or absolute name; ``KeyError`` if unknown."""
    bare = name.lstrip("/")
    for spec in ALL_TOPICS:
        if spec.name == bare:
            return spec
    raise KeyError(f"unknown topic {name!r}")
