"""The four controller nodes of the walking graph in one process: ``solo-launch --layout
controllers``, the realtime default.

The nodes are the same rclpy nodes, with the same parameters, and still talk over topics; only
the process boundary moves. With one process per node every sample goes to each subscribing
process on its own (a shared-memory send and a wake-up of that process's DDS thread), and on this
2-core VM that was most of the graph's CPU: a paced publish of one Odometry to four subscriber
processes cost a median 0.5-1 ms. In one process the four nodes share one DDS participant, so a
sample from the sim bridge reaches them in one delivery and their own topics stay in the process.
Measured in one slow hour, back to back, 30 s realtime soaks: one process per node 64 % of the
commands late (median latency 7.95 ms), fell at 4.4 s; controllers in one process 12 % and
9.4 % late (3.15 and 3.1 ms), one fell at 15.7 s and one passed.

The price is that the four nodes share one interpreter: a crash of one takes the others down, and
``solo-launch`` restarts them together (``controllers`` in the summary's faults). The sim bridge
and the recorder stay processes of their own, so the driver's watchdog and the recording outlive
the controllers.
"""

from __future__ import annotations

from solo_msgs_py.spinning import run_node_process
from solo_sim_bridge.launch import graph_nodes

# The order the nodes are built in, which is the order in which the one DDS participant hands a
# sample to their readers and so the order of their callbacks: the nodes on the path from the
# joints to the motors first. In realtime the stance node answers a tick with the newest swing
# torques at hand, so it goes first and its command does not wait for the estimator and gait
# node, which work for the next tick. In lockstep the order changes nothing. 30 s realtime soaks,
# alternated in one hour: 4.9 % and 7.0 % of the commands late (median latency 2.8 ms) in this
# order, 11.8 % and 22.4 % (3.1, 3.6 ms) in the graph's order (estimator, gait, swing, stance).
PATH_FIRST = ("stance_controller", "swing_controller", "state_estimator", "gait_scheduler")


def main(args: list[str] | None = None) -> None:
    # Each node takes its own section of the launcher's --params-file (rclpy's global args).
    # Built in PATH_FIRST order: see there.
    specs = sorted(graph_nodes("walk"), key=lambda spec: PATH_FIRST.index(spec.name))
    run_node_process([spec.factory for spec in specs], args)


if __name__ == "__main__":
    main()
