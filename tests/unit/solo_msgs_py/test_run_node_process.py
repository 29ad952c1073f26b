"""``run_node_process``: the life of a node process that every ``main()`` shares."""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent(
    """
    import sys
    import rclpy
    from rclpy.node import Node
    from solo_msgs_py.spinning import SPINNING_MESSAGE, run_node_process

    ticks = []

    class Ticking(Node):
        def __init__(self, name):
            super().__init__(name)
            self.create_timer(0.01, lambda: ticks.append(name))

    def broken():
        raise RuntimeError("factory failed")

    factories = [lambda: Ticking("first"), lambda: Ticking("second")]
    if sys.argv[1] == "broken":
        factories.insert(1, broken)
    closed = []
    try:
        run_node_process(
            factories,
            stop=lambda nodes: len(ticks) >= 6,
            close=lambda node: closed.append(node.get_name()),
        )
    finally:
        print("closed", closed, "ok", rclpy.ok(), "ticks", len(ticks) >= 6, flush=True)
    """
)


def run(mode: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=60
    )


def test_the_nodes_spin_until_stop_then_each_is_closed_and_rclpy_shut_down():
    proc = run("ok")
    assert proc.returncode == 0, proc.stderr
    assert "closed ['first', 'second'] ok False ticks True" in proc.stdout
    assert "up and spinning" in proc.stderr  # announced by the last node, for the supervisor
    assert "[second]" in proc.stderr.split("up and spinning")[0].splitlines()[-1]


def test_a_failing_factory_still_closes_the_nodes_built_before_it():
    proc = run("broken")
    assert proc.returncode == 1
    assert "RuntimeError: factory failed" in proc.stderr
    assert "closed ['first'] ok False ticks False" in proc.stdout
