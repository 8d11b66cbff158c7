"""Polling a condition, and reading a child's output, with a deadline (for the bridge and process
tests and bench/bench_bridges.py; not a test module). The deadline only bounds a failing wait; no test
asserts on how long a wait took."""
from __future__ import annotations

import time


def wait_until(cond, timeout: float = 10.0, step_s: float = 0.005) -> bool:
    """Call cond() every step_s s until it is true or `timeout` s have passed; its last value."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step_s)
    return cond()


def readline_within(proc, timeout: float, what: str = "") -> str:
    """The next line of proc.stdout (a text pipe), read in a helper thread so that a child that
    never writes it fails the test after `timeout` s (AssertionError naming `what`) instead of
    hanging it; an AssertionError too if the pipe closes first (the child's exit status in it).
    A timed-out read is left to end when the caller kills the child (its pipe then closes)."""
    import threading

    box = []

    def read():
        try:
            box.append(proc.stdout.readline())
        except BaseException as err:  # noqa: BLE001 - handed to the caller
            box.append(err)

    reader = threading.Thread(target=read, name=f"readline {what}", daemon=True)
    reader.start()
    reader.join(timeout)
    label = what or f"pid {proc.pid}"
    if reader.is_alive():
        raise AssertionError(f"no line from {label} within {timeout:g} s (exit status so far: {proc.poll()})")
    if isinstance(box[0], BaseException):
        raise box[0]
    if box[0] == "":
        try:
            rc = proc.wait(timeout=5.0)
        except Exception:  # noqa: BLE001 - still running with its stdout closed
            rc = None
        raise AssertionError(f"{label} closed its output instead of writing a line (exit status {rc})")
    return box[0]
