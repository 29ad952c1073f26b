"""Run the control loop's processes under ``SCHED_FIFO`` in realtime mode.

Why. A realtime run shares two cores between the sim bridge, the controllers, the recorder and
the launcher. Under the default scheduler (CFS) a controller that wakes for its tick can wait
behind the recorder's time slice, and every such wait is a late command. Realtime robot stacks
run their control threads under a realtime policy for exactly this reason (ros2_control's
controller manager asks for ``SCHED_FIFO``, cyclictest measures under it): a ``SCHED_FIFO``
thread that wakes preempts every normal thread at once. The recorder and the launcher's monitor
stay normal: they have deep queues and catch up in the idle time.

Measured on this 2-core VM, 60 s realtime soaks with turns, alternated in the same minutes
(controllers layout, CPU wake-up latency held): normal scheduling 20.4 % and 36.8 % of the
commands late (p99 latency 15.5 and 15.3 ms, falls at 43.0 and 6.0 s); ``SCHED_FIFO`` 0.5 %
and 2.8 % late (p99 2.9 and 7.6 ms), no fall.

How. The launcher sets the policy on every thread of the sim bridge's and the controllers'
processes (``/proc/PID/task``: the DDS middleware's threads too), and again every
:data:`REFRESH_S` for threads started later and for restarted processes. The kernel's realtime
throttling (``sched_rt_runtime_us``, 95 % by default) keeps a runaway realtime thread from
locking the machine. Setting a realtime policy needs root, ``CAP_SYS_NICE`` or an ``rtprio``
limit; without it the run goes on and the summary says why.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

# SCHED_FIFO priority of the control loop in realtime: low among realtime priorities (1..99),
# so the kernel's own realtime threads (migration, watchdogs, threaded interrupts at 50) stay
# above it, and above every normal thread.
REALTIME_FIFO_PRIORITY = 10
MAX_PRIORITY = 99
REFRESH_S = 0.5  # s wall between two passes over the processes' threads
PROC = Path("/proc")


def parse_priority(text: str) -> int | None:
    """``--realtime-priority`` value: a ``SCHED_FIFO`` priority 1..99, or ``off`` (None).

    Raises ``ValueError`` naming the option for anything else.
    """
    value = text.strip().lower()
    if value == "off":
        return None
    try:
        priority = int(value)
    except ValueError:
        raise ValueError(
            f"--realtime-priority must be a SCHED_FIFO priority 1..{MAX_PRIORITY} or 'off', "
            f"got {text!r}"
        ) from None
    if not 1 <= priority <= MAX_PRIORITY:
        raise ValueError(
            f"--realtime-priority must be in 1..{MAX_PRIORITY} or 'off', got {priority}"
        )
    return priority


def _set_fifo(tid: int, priority: int) -> None:
    os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))


def _policy(tid: int) -> tuple[int, int]:
    return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority


class FifoScheduling:
    """Keeps every thread of the given processes under ``SCHED_FIFO`` at ``priority``.

    ``priority`` None does nothing. Call :meth:`apply` as often as convenient with the
    processes of the moment (name -> pid); it passes over their threads at most every
    ``refresh_s``. The first refusal (no permission) stops the attempts and is reported by
    :meth:`summary`; threads and processes that end meanwhile are skipped.
    """

    def __init__(
        self,
        priority: int | None,
        *,
        refresh_s: float = REFRESH_S,
        proc: Path = PROC,
        set_policy: Callable[[int, int], None] = _set_fifo,
        get_policy: Callable[[int], tuple[int, int]] = _policy,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if priority is not None and (
            isinstance(priority, bool)
            or not isinstance(priority, int)
            or not 1 <= priority <= MAX_PRIORITY
        ):
            raise ValueError(f"priority must be an int in 1..{MAX_PRIORITY}, got {priority!r}")
        self.priority = priority
        self._refresh_s = refresh_s
        self._proc = proc
        self._set_policy = set_policy
        self._get_policy = get_policy
        self._clock = clock
        self._next_pass = -float("inf")
        self._refused: str | None = None
        self._threads: dict[str, int] = {}  # process name -> threads seen under the policy

    def apply(self, processes: Mapping[str, int]) -> None:
        """Put every thread of ``processes`` (name -> pid) under the policy, if it is time."""
        if self.priority is None or self._refused is not None:
            return
        now = self._clock()
        if now < self._next_pass:
            return
        self._next_pass = now + self._refresh_s
        wanted = (os.SCHED_FIFO, self.priority)
        for name, pid in processes.items():
            try:
                tids = [int(t) for t in os.listdir(self._proc / str(pid) / "task")]
            except OSError:
                continue  # the process ended
            held = 0
            for tid in tids:
                try:
                    if self._get_policy(tid) != wanted:
                        self._set_policy(tid, self.priority)
                    held += 1
                except PermissionError as exc:
                    self._refused = (
                        f"cannot set SCHED_FIFO on {name} (pid {pid}): {exc.strerror} "
                        "(needs root, CAP_SYS_NICE or an rtprio limit)"
                    )
                    return
                except OSError:
                    continue  # the thread ended (ProcessLookupError)
            self._threads[name] = max(self._threads.get(name, 0), held)

    def summary(self) -> dict[str, Any]:
        """``requested`` priority (None: not asked), ``held``, ``detail``, ``threads`` per
        process (the most seen under the policy at once)."""
        if self.priority is None:
            return {"requested": None, "held": False, "detail": "not requested", "threads": {}}
        if self._refused is not None:
            return {
                "requested": self.priority,
                "held": False,
                "detail": self._refused,
                "threads": dict(self._threads),
            }
        held = bool(self._threads)
        return {
            "requested": self.priority,
            "held": held,
            "detail": f"SCHED_FIFO {self.priority}" if held else "no process to apply it to",
            "threads": dict(self._threads),
        }
