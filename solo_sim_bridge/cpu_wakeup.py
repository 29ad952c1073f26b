"""Keep the CPUs from sleeping during a realtime run: a PM QoS CPU wake-up latency request.

Why. Between two ticks every node process sleeps for most of the 6 ms period. On this machine
(a KVM guest whose idle driver halts the vCPU: ``cpuidle`` ``haltpoll`` with
``guest_halt_poll_ns=0``) a halted vCPU hands its core to the host, and the caches and TLBs come
back cold: the first ``serialize_message`` of an Odometry after a 6 ms sleep took 158-185 µs
against 10 µs warm (2 ms sleep: 89-93 µs), and since each tick runs every line of a node's code
once, the whole tick runs cold. A realtime 6 ms graph then spent 1.7 of its 2 cores and missed
most deadlines.

The fix is the one realtime robot setups use (cyclictest does the same by default): hold a
request on ``/dev/cpu_dma_latency``, the kernel's PM QoS interface, for the largest CPU wake-up
latency the run tolerates. With 0 µs the idle governor only uses the polling idle state, so an
idle vCPU keeps running and stays warm. Measured on this VM: the first call after a 6 ms sleep
22 µs (warm: 10-13 µs); a 40 s realtime soak went from 59 % late commands (median latency
6.35 ms, fell at 5.4 s) to 10.6 % (4.25 ms, no fall). Lockstep gains nothing (its processes
rarely sleep), so ``solo-launch`` holds it only in realtime mode.

The cost: idle cores poll instead of sleeping, so the machine draws more power while the run
lasts. The request lives exactly as long as the file descriptor: the kernel drops it when the
holder closes it or dies, even by SIGKILL, so a crashed launcher cannot leave it behind.

Writing the device needs root (it is ``crw------- root``); without it the run goes on and the
summary says why the request was not held.
"""

from __future__ import annotations

import contextlib
import os
import struct
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

PM_QOS_DEVICE = Path("/dev/cpu_dma_latency")
MAX_LATENCY_US = 2_000_000_000  # the device takes a signed 32-bit value in µs


@dataclass(frozen=True)
class WakeupLatencyHold:
    """What a run asked for and got: ``requested_us`` None means not asked."""

    requested_us: int | None
    held: bool
    detail: str

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def parse_latency_us(text: str) -> int | None:
    """``--cpu-wakeup-latency`` value: whole µs in [0, 2e9], or ``off`` (None).

    Raises ``ValueError`` naming the option for anything else.
    """
    value = text.strip().lower()
    if value == "off":
        return None
    try:
        us = int(value)
    except ValueError:
        raise ValueError(
            f"--cpu-wakeup-latency must be whole microseconds >= 0 or 'off', got {text!r}"
        ) from None
    if not 0 <= us <= MAX_LATENCY_US:
        raise ValueError(
            f"--cpu-wakeup-latency must be in [0, {MAX_LATENCY_US}] µs or 'off', got {us}"
        )
    return us


@contextlib.contextmanager
def cpu_wakeup_latency(
    max_us: int | None, device: Path = PM_QOS_DEVICE
) -> Iterator[WakeupLatencyHold]:
    """Hold a PM QoS request of at most ``max_us`` µs CPU wake-up latency inside the block.

    ``max_us`` None holds nothing. A device that cannot be opened or written (no root, no such
    file, a container without it) is not an error: the hold says why, and the block runs anyway.
    """
    if max_us is None:
        yield WakeupLatencyHold(None, False, "not requested")
        return
    if not isinstance(max_us, int) or isinstance(max_us, bool) or not 0 <= max_us <= MAX_LATENCY_US:
        raise ValueError(f"max_us must be an int in [0, {MAX_LATENCY_US}], got {max_us!r}")
    try:
        fd = os.open(device, os.O_WRONLY)  # not inherited by child processes (O_CLOEXEC)
    except OSError as exc:
        yield WakeupLatencyHold(max_us, False, f"cannot open {device}: {exc.strerror}")
        return
    try:
        try:
            os.write(fd, struct.pack("=i", max_us))
        except OSError as exc:
            yield WakeupLatencyHold(max_us, False, f"cannot write {device}: {exc.strerror}")
            return
        yield WakeupLatencyHold(max_us, True, f"held on {device}")
    finally:
        os.close(fd)
