"""The launcher's DDS teardown has a deadline: a middleware that deadlocks while destroying
its nodes (Fast DDS 2.14, round 20) must not keep a finished run from ending."""

import threading
import time

import pytest

from solo_sim_bridge import launch


class _Node:
    def __init__(self, block: threading.Event | None = None) -> None:
        self.destroyed = False
        self._block = block

    def destroy_node(self) -> None:
        if self._block is not None:
            self._block.wait()  # a destroy that never returns (until the test lets it go)
        self.destroyed = True


@pytest.fixture(autouse=True)
def _fresh_flag(monkeypatch):
    monkeypatch.setattr(launch, "dds_teardown_hung", threading.Event())
    shutdowns = []
    import rclpy

    monkeypatch.setattr(rclpy, "try_shutdown", lambda: shutdowns.append(True))
    return shutdowns


def test_a_teardown_that_returns_destroys_every_node_and_shuts_down(_fresh_flag):
    nodes = [_Node(), _Node()]
    assert launch.finish_dds(nodes, timeout_s=5.0)
    assert all(n.destroyed for n in nodes)
    assert _fresh_flag == [True]
    assert not launch.dds_teardown_hung.is_set()


def test_a_teardown_that_hangs_is_left_behind_and_says_so(capsys):
    release = threading.Event()
    started = time.monotonic()
    try:
        assert not launch.finish_dds([_Node(block=release)], timeout_s=0.2)
        assert time.monotonic() - started < 5.0
        assert launch.dds_teardown_hung.is_set()
        assert "teardown did not finish" in capsys.readouterr().err
    finally:
        release.set()  # let the daemon thread end


class _Exited(Exception):
    pass


def test_main_leaves_with_the_run_code_when_the_teardown_hung(monkeypatch):
    def hard_exit(code):
        raise _Exited(code)

    monkeypatch.setattr(launch, "run", lambda argv: (launch.dds_teardown_hung.set(), 3)[1])
    monkeypatch.setattr(launch.os, "_exit", hard_exit)
    with pytest.raises(_Exited) as exited:
        launch.main([])
    assert exited.value.args == (3,)


def test_main_exits_normally_otherwise(monkeypatch):
    exits = []
    monkeypatch.setattr(launch, "run", lambda argv: 0)
    monkeypatch.setattr(launch.os, "_exit", lambda code: exits.append(code))
    monkeypatch.setattr(launch.sys, "exit", lambda code: exits.append(("sys.exit", code)))
    launch.main([])
    assert exits == [("sys.exit", 0)]
