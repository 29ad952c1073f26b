"""How every entry point spins: :func:`spin_some` (``EventsExecutor`` runs its callbacks for a
while) in a loop that checks its stop condition in between.

Measured here (rclpy 7.1.6 from PyPI): ``EventsExecutor.spin()`` busy-waits at 100 % of a core
while idle and does not return on SIGINT/SIGTERM, so nothing here calls it. A loop of
``spin_once(timeout_sec)`` sleeps when idle and sees the shutdown, but returns to Python after
every callback: the loop's own checks and the GIL hand-over cost about 7 µs per callback, and a
2 ms tick of the single-process graph has about 28 of them. ``spin_until_future_complete(future,
timeout_sec)`` runs every callback due within ``timeout_sec`` in one call, also sleeps when idle
(0.2 % of a core, as ``spin_once``), and returns at the timeout or once ``future`` is done: an
in-process ping-pong (two callbacks per round trip) took 35-37 µs per round trip that way
against 49-53 µs with ``spin_once``.
"""

from __future__ import annotations

import gc
from collections.abc import Callable, Sequence
from typing import Any

SPIN_TIMEOUT_S = 0.1  # s: longest spin (busy or idle) before the loop re-checks its stop condition
# Logged by spin_until(..., announce=node) once a node process is built and starts spinning; the
# launcher's supervisor reads it in the node's log to time how long a restarted node has been up.
SPINNING_MESSAGE = "up and spinning"


def make_executor(context: Any = None) -> Any:
    """The executor every node runs in (``EventsExecutor``: 2-8x faster than the default)."""
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context) if context is not None else EventsExecutor()


def spin_some(executor: Any, timeout_sec: float, until: Any = None) -> None:
    """Run ``executor``'s callbacks for ``timeout_sec`` of wall time, or until ``until`` (an
    ``rclpy.task.Future``) is done. Raises ``ExternalShutdownException`` once the context
    has shut down (Ctrl-C, SIGTERM), as ``spin_once`` does."""
    from rclpy.task import Future

    executor.spin_until_future_complete(
        until if until is not None else Future(), timeout_sec=timeout_sec
    )


def freeze_startup_heap() -> None:
    """Collect once, then exempt every object alive now from later collections (``gc.freeze``).

    Call it when a process has built its nodes and is about to spin. A node process holds about
    90 000 objects after start-up (pinocchio models, OSQP, numpy, rclpy), and a full collection
    walks all of them: 43 ms measured, twenty 2 ms ticks, often enough to leave a realtime trot
    without commands for that long (a 50 ms stall preceded a fall). After the freeze a full
    collection walks only what was allocated since (0.01 ms measured). The frozen objects are
    still freed by reference counting; only reference cycles among them stay.
    """
    gc.collect()
    gc.freeze()


def spin_until(
    executor: Any,
    stop: Callable[[], bool] = lambda: False,
    context: Any = None,
    announce: Any = None,
) -> None:
    """Spin until ``stop()`` is true or the context shuts down (Ctrl-C, SIGTERM), after
    :func:`freeze_startup_heap`. ``announce``, a node, logs ``SPINNING_MESSAGE`` first."""
    import rclpy

    freeze_startup_heap()
    if announce is not None:
        announce.get_logger().info(SPINNING_MESSAGE)
    while rclpy.ok(context=context) and not stop():
        spin_some(executor, SPIN_TIMEOUT_S)


def run_node_process(
    factories: Sequence[Callable[[], Any]],
    args: list[str] | None = None,
    *,
    stop: Callable[[Sequence[Any]], bool] | None = None,
    announce: bool = True,
    close: Callable[[Any], None] | None = None,
) -> None:
    """The whole life of a node process, what every ``main()`` does: DDS kept on this machine
    (``configure_local_dds``), ``rclpy.init(args)``, the nodes built in ``factories`` order
    and spun in one executor (:func:`spin_until`) until ``stop(nodes)`` or a shutdown (Ctrl-C,
    SIGTERM); then ``close(node)`` and ``destroy_node()`` for each node built, even after an
    error, and ``rclpy.try_shutdown()``. ``announce`` logs :data:`SPINNING_MESSAGE` from the
    last node (the supervisor reads it)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from solo_msgs_py.local_dds import configure_local_dds
    from solo_msgs_py.params import (
        CONFIG_ERROR_EXIT,
        CONFIG_ERROR_MARK,
        REFUSED_PARAMETER_ERRORS,
        reject_undeclared_parameters,
        strict_parameters,
    )

    configure_local_dds()
    rclpy.init(args=args)
    nodes: list[Any] = []
    try:
        for factory in factories:
            try:
                node = factory()
            except REFUSED_PARAMETER_ERRORS as exc:
                # A parameter value the node refuses (out of range, of the wrong type): one
                # line that names it, and the exit code after which the launcher does not
                # restart the process, which would only fail the same way again.
                name = getattr(factory, "__name__", "node")
                rclpy.logging.get_logger(name).error(f"{CONFIG_ERROR_MARK} {exc}")
                raise SystemExit(CONFIG_ERROR_EXIT) from exc
            nodes.append(node)
            try:
                if strict_parameters():  # under solo-launch (see solo_msgs_py.params)
                    reject_undeclared_parameters(nodes[-1])
            except ValueError as exc:
                nodes[-1].get_logger().error(str(exc))
                raise SystemExit(CONFIG_ERROR_EXIT) from exc
        executor = make_executor()
        for node in nodes:
            executor.add_node(node)
        spin_until(
            executor,
            (lambda: stop(nodes)) if stop is not None else (lambda: False),
            announce=nodes[-1] if announce and nodes else None,
        )
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            if close is not None:
                close(node)
            node.destroy_node()
        rclpy.try_shutdown()
