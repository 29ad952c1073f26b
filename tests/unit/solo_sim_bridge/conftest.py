"""Fixtures shared by the supervisor tests (test_deaf_recorder, test_mute_node)."""

from __future__ import annotations

import subprocess
import sys

import pytest

# A stand-in node that SIGINT stops, as rclpy's handler stops a real one, even when the suite
# runs with SIGINT ignored (a background job of a non-interactive shell passes that on).
SIGINT_STOPS_IT = (
    "import signal, time; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "print('ready', flush=True); time.sleep(60)"
)


@pytest.fixture
def stand_in_process():
    """A child process that sleeps until SIGINT (or the end of the test) stops it."""
    process = subprocess.Popen(
        [sys.executable, "-c", SIGINT_STOPS_IT], stdout=subprocess.PIPE, text=True
    )
    assert process.stdout.readline().strip() == "ready"  # its SIGINT handler is in place
    yield process
    process.kill()
    process.wait()
