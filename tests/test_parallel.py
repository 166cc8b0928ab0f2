"""The worker processes of a carve (app.parallel): a block that ends while its workers are busy,
or while a call is still on its way to one, ends at once and leaves no thread behind (a thread
blocked on a dead worker's pipe would hang the program's exit for ever)."""

import threading
import time

import numpy as np
import pytest

from dscarver_wb.app import parallel, progress
from dscarver_wb.core.errors import Interrupted


def pool_threads():
    """Threads that would hold the interpreter's exit (the pool's manager is one; daemons are not)."""
    return [t for t in threading.enumerate() if t is not threading.main_thread() and not t.daemon]


def busy_calls(count, values=8_000_000):
    """Sorting calls large enough to keep both workers busy while a third is still being fed."""
    generator = np.random.default_rng(7)
    return [(np.sort, (generator.random(values + k),), {}) for k in range(count)]


@pytest.mark.skipif(parallel.DEFAULT_WORKERS < 2, reason="needs two cores")
def test_a_block_left_with_calls_in_flight_ends_at_once_and_leaves_no_thread():
    before = set(pool_threads())
    started = time.monotonic()
    with parallel.workers(2):
        assert parallel.prefetch(busy_calls(3)) == 3
        time.sleep(1.0)     # two calls computing, the third blocked on its way to a busy worker
        left = time.monotonic()
    assert time.monotonic() - left < 6.0
    deadline = time.monotonic() + 5.0
    while set(pool_threads()) - before and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not set(pool_threads()) - before, [t.name for t in pool_threads()]
    assert time.monotonic() - started < 15.0


@pytest.mark.skipif(parallel.DEFAULT_WORKERS < 2, reason="needs two cores")
def test_a_stopped_run_does_not_wait_for_a_prefetched_result():
    calls = busy_calls(2)
    with parallel.workers(2):
        parallel.prefetch(calls)
        progress._state["signal"] = 2      # as progress's SIGINT handler leaves it
        try:
            started = time.monotonic()
            with pytest.raises(Interrupted):
                parallel.call(*calls[0])
            assert time.monotonic() - started < parallel.POLL_S   # the digest, not a poll
        finally:
            progress._state["signal"] = None


def test_results_are_the_workers_or_computed_here_alike():
    calls = busy_calls(2, values=50_000)
    with parallel.workers(2):
        parallel.prefetch(calls)
        on_workers = [parallel.call(f, a, k) for f, a, k in calls]
    here = [f(*a, **k) for f, a, k in calls]
    assert all(np.array_equal(a, b) for a, b in zip(on_workers, here))
