"""Waiting for a condition with a deadline, never for a fixed time: on a
loaded machine a fixed sleep is either too short (a flaky test) or too long
(a slow one)."""

import time


def wait_until(predicate, timeout_s, poll_s=0.005):
    """Call predicate() until it is true or timeout_s [s] of wall time have
    passed; return its last value (the caller asserts what it needs)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value or time.monotonic() >= deadline:
            return value
        time.sleep(poll_s)
