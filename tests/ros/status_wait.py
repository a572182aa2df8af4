"""The rostests' wait for a status: the first of the statuses a subscriber collects (a list of
(monotonic time received, message) under a lock) that arrived after `since` and satisfies
`predicate`, or an AssertionError that names what did not come."""

import time


def first_status(statuses, lock, predicate, what, since, timeout_s):
    deadline = time.monotonic() + timeout_s
    seen = 0
    while time.monotonic() < deadline:
        with lock:
            batch = [m for t, m in statuses if t >= since][seen:]
        for msg in batch:
            seen += 1
            if predicate(msg):
                return msg
        time.sleep(0.01)
    raise AssertionError(f"no status within {timeout_s} s: {what}")
