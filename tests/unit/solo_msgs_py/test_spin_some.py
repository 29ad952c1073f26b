"""spin_some: every callback due within the timeout in one call, early once the future is
done, asleep when idle, and the shutdown seen."""

from __future__ import annotations

import resource
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.context import Context  # noqa: E402
from rclpy.executors import ExternalShutdownException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.task import Future  # noqa: E402
from std_msgs.msg import UInt64  # noqa: E402

from solo_msgs_py.local_dds import configure_local_dds, pick_domain_id  # noqa: E402
from solo_msgs_py.spinning import make_executor, spin_some  # noqa: E402

ROUND_TRIPS = 200


@pytest.fixture
def ping_pong():
    """Two nodes in one executor that bounce a counter ROUND_TRIPS times once it is sent;
    ``done`` completes at the last one."""
    domain_id = pick_domain_id()
    configure_local_dds(domain_id=domain_id)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    a, b = Node("ping", context=context), Node("pong", context=context)
    ping = a.create_publisher(UInt64, "ping", 10)
    pong = b.create_publisher(UInt64, "pong", 10)
    done, received = Future(), []

    def on_pong(msg):
        received.append(msg.data)
        if len(received) == ROUND_TRIPS:
            done.set_result(True)
        elif len(received) < ROUND_TRIPS:
            ping.publish(UInt64(data=msg.data + 1))

    b.create_subscription(UInt64, "ping", pong.publish, 10)
    a.create_subscription(UInt64, "pong", on_pong, 10)
    executor = make_executor(context=context)
    executor.add_node(a)
    executor.add_node(b)
    deadline = time.monotonic() + 10.0
    while not (ping.get_subscription_count() and pong.get_subscription_count()):
        assert time.monotonic() < deadline, "the two nodes never matched"
        spin_some(executor, 0.05)
    yield executor, ping, done, received, context
    executor.shutdown()
    a.destroy_node()
    b.destroy_node()
    rclpy.try_shutdown(context=context)


def test_one_call_runs_every_callback_and_returns_once_the_future_is_done(ping_pong):
    executor, ping, done, received, _ = ping_pong
    ping.publish(UInt64(data=0))
    start = time.monotonic()
    spin_some(executor, 30.0, until=done)
    assert done.done() and received == list(range(ROUND_TRIPS))
    assert time.monotonic() - start < 15.0  # back at the future, not at the 30 s timeout


def test_without_a_future_it_returns_at_the_timeout_and_sleeps_when_idle(ping_pong):
    executor, *_ = ping_pong
    usage = resource.getrusage(resource.RUSAGE_SELF)
    cpu_before = usage.ru_utime + usage.ru_stime
    start = time.monotonic()
    spin_some(executor, 0.5)
    elapsed = time.monotonic() - start
    usage = resource.getrusage(resource.RUSAGE_SELF)
    assert 0.45 <= elapsed < 5.0
    assert usage.ru_utime + usage.ru_stime - cpu_before < 0.25 * elapsed  # no busy wait


def test_a_shut_down_context_raises_as_spin_once_does(ping_pong):
    executor, *_, context = ping_pong
    rclpy.try_shutdown(context=context)
    with pytest.raises(ExternalShutdownException):
        spin_some(executor, 0.1)
