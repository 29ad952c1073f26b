"""solo-launch: which lines of a node process's output reach the launcher's terminal."""

from __future__ import annotations

from pathlib import Path

from solo_sim_bridge.launch import MAX_ECHOED_WARNINGS, ChildOutput

LOG = Path("/tmp/logs/state_estimator.log")
INTERRUPTED_IMPORT = """\
Traceback (most recent call last):
  File "<frozen runpy>", line 198, in _run_module_as_main
  File "/work/main/solo_estimator/node.py", line 42, in <module>
    from solo_msgs_py import convert, topics
KeyboardInterrupt
"""
CRASH = """\
Traceback (most recent call last):
  File "/work/main/solo_estimator/node.py", line 300, in _on_joints
    x = 1 / 0
        ~~^~~
ZeroDivisionError: division by zero
"""


def _echoed(output: ChildOutput, text: str) -> list[str]:
    lines = [output.feed(line) for line in text.splitlines(keepends=True)]
    return [line for line in lines if line is not None]


def test_a_child_interrupted_while_importing_is_not_an_error() -> None:
    # What a node process stopped during its imports prints (seen when another node's refused
    # parameter ended the run at once): nothing of it reaches the terminal.
    output = ChildOutput(LOG)
    assert _echoed(output, INTERRUPTED_IMPORT) == []
    assert output.errors == 0


def test_a_crash_echoes_its_exception_and_where_the_rest_is() -> None:
    output = ChildOutput(LOG)
    (echo,) = _echoed(output, "some info line\n" + CRASH + "after\n")
    assert echo == (
        f"Traceback, ending in: ZeroDivisionError: division by zero (the whole of it in {LOG})\n"
    )
    assert output.errors == 1


def test_errors_always_and_the_first_warnings_are_echoed() -> None:
    output = ChildOutput(LOG)
    error = "[ERROR] [1.0] [estimator]: lost the IMU\n"
    warnings = [f"[WARN] [1.0] [estimator]: late {k}\n" for k in range(MAX_ECHOED_WARNINGS + 5)]
    echoed = _echoed(output, "[INFO] [1.0] [estimator]: up\n" + error + "".join(warnings))
    assert echoed == [error, *warnings[:MAX_ECHOED_WARNINGS]]
    assert (output.errors, output.warnings) == (1, MAX_ECHOED_WARNINGS + 5)


def test_a_chained_traceback_echoes_each_exception() -> None:
    chained = CRASH + "\nDuring handling of the above exception, another exception occurred:\n\n"
    output = ChildOutput(LOG)
    echoed = _echoed(output, chained + CRASH.replace("ZeroDivisionError", "RuntimeError"))
    assert [e.split(" (the whole")[0] for e in echoed] == [
        "Traceback, ending in: ZeroDivisionError: division by zero",
        "Traceback, ending in: RuntimeError: division by zero",
    ]
