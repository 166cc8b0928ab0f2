"""The operations' core calls on every core.

FreeCAD recomputes a document's objects one after another in one thread, but the finishing and
rest operations of a carve are independent: each is one core call (core.finish) on its own
surface, axis and tool against the same part. Before such operations are recomputed, `prefetch`
hands their calls to worker processes (processes, not threads: the GIL would serialise the
Python-level loops of the core), in the order FreeCAD will ask for them, and returns at once, so
the workers compute while FreeCAD goes on (with roughing, the finishing is computed while the
stock is cleared). When an operation's compute comes to its call (`call`), it takes the worker's
result if the call is the one prefetched (a digest of the pickled function and arguments), and
otherwise, or when the worker failed, computes it itself, so its errors are its own. Results are
the same in one process or several: the calls are deterministic (seeded), only where they run
changes.

Workers are fresh interpreters of the workbench's virtual environment (spawned: a forked FreeCAD
would inherit Embree's and Qt's threads in a broken state), ignore SIGINT (the parent stops
them), import only the core, and live for one `workers()` block; outside one everything runs
in the calling process. While waiting for a result, every half second the run's progress
reporting is asked whether to stop (Ctrl-C, SIGTERM, the GUI's Esc), and a stopped run kills its
workers.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import pickle
import signal
import sys
from concurrent.futures import ProcessPoolExecutor, TimeoutError as FutureTimeout
from contextlib import contextmanager

from . import progress
from ..core.errors import Cancelled
from ..environment import VENV

DEFAULT_WORKERS = max(1, min(2, os.cpu_count() or 1))
POLL_S = 0.5
SINGLE_THREADED = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

_state = {"pool": None, "pending": {}, "count": 1}


def _interpreter() -> str | None:
    """The Python the workers run: the venv's (in FreeCAD's GUI sys.executable is FreeCAD)."""
    for candidate in (os.path.join(VENV, "bin", "python"), sys.executable):
        if candidate and os.path.basename(candidate).startswith("python") and os.access(candidate, os.X_OK):
            return candidate
    return None


def _quiet() -> None:
    """Worker start: Ctrl-C reaches the whole process group; the parent decides."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def workers(count: int = DEFAULT_WORKERS):
    """A block whose prefetched calls run on `count` worker processes (1: none, all in this
    process). Nested blocks share the outer one's workers."""
    if _state["pool"] is not None or count <= 1 or _interpreter() is None:
        yield
        return
    context = multiprocessing.get_context("spawn")
    context.set_executable(_interpreter())
    pool = ProcessPoolExecutor(max_workers=count, mp_context=context, initializer=_quiet)
    _state["pool"], _state["count"] = pool, count
    # The workers start with the first call, with this environment: one BLAS and OpenMP thread
    # each (the workers are the parallelism; their threads would only contend for the cores).
    saved = {name: os.environ.get(name) for name in SINGLE_THREADED}
    os.environ.update(SINGLE_THREADED)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        _state["pool"], pending = None, _state["pending"]
        _state["pending"] = {}
        for future in pending.values():
            future.cancel()
        processes = list(getattr(pool, "_processes", {}).values())
        call_queue, result_queue = getattr(pool, "_call_queue", None), getattr(pool, "_result_queue", None)
        # Before the workers die: a call still being fed to a killed worker leaves the call
        # queue's feeder blocked in write() for good (this process holds the pipe's other end),
        # and the pool's manager must not join it (the interpreter's exit joins the manager).
        if call_queue is not None and hasattr(call_queue, "cancel_join_thread"):
            call_queue.cancel_join_thread()
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:       # a stopped run does not wait for a call in flight
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(5)
        # A result a killed worker sent half of leaves the manager in recv(), waiting for the
        # rest: closing this process's copy of the pipe's writing end (nothing else here closes
        # it: shutdown(wait=False) leaves it) makes it read the end of the pipe instead.
        writer = getattr(result_queue, "_writer", None)
        if writer is not None and hasattr(writer, "close"):
            writer.close()


def count() -> int:
    """The worker processes of the current block (1: this process alone)."""
    return _state["count"] if _state["pool"] is not None else 1


def _pickled(function, args: tuple, kwargs: dict) -> bytes:
    return pickle.dumps((function.__module__, function.__qualname__, args, kwargs), protocol=5)


def _digest(function, args: tuple, kwargs: dict, pickled: bytes | None = None) -> str:
    return hashlib.blake2b(pickled or _pickled(function, args, kwargs), digest_size=20).hexdigest()


def _run(function, args, kwargs):
    return function(*args, **kwargs)


def prefetch(calls: list) -> int:
    """Start the calls [(function, args, kwargs)] on the workers (none outside a `workers()`
    block), the largest inputs first (the longest calls, so that the last to finish is short);
    returns how many were started."""
    pool = _state["pool"]
    if pool is None:
        return 0
    pickled = [_pickled(*c) for c in calls]
    started = 0
    for k in sorted(range(len(calls)), key=lambda k: -len(pickled[k])):
        key = _digest(*calls[k], pickled[k])
        if key not in _state["pending"]:
            _state["pending"][key] = pool.submit(_run, *calls[k])
            started += 1
    return started


def call(function, args: tuple, kwargs: dict, progress_report=None):
    """function(*args, **kwargs, progress=progress_report): a worker's result when the call was
    prefetched and succeeded, else computed here."""
    future = _state["pending"].pop(_digest(function, args, kwargs), None) if _state["pending"] else None
    if future is not None:
        while True:
            # A stopped run ends here at once: FreeCAD goes on recomputing the remaining
            # operations after one raised, and each would wait a poll for its result first.
            progress.check()
            try:
                return future.result(timeout=POLL_S)
            except FutureTimeout:
                if progress_report is not None:
                    progress_report("on another core", 0.5)
                else:
                    progress.check()
            except Cancelled:       # a signal that came while waiting
                raise
            except Exception:       # the worker failed (or died): this process finds out why
                break
    return function(*args, **kwargs, progress=progress_report)


def map_calls(function, arguments: list) -> list:
    """[function(*args) for args in arguments], on the workers inside a `workers()` block (a call
    whose worker failed is made again here, so its errors are its own)."""
    pool = _state["pool"]
    if pool is None or len(arguments) < 2:
        return [function(*args) for args in arguments]
    futures = [pool.submit(_run, function, args, {}) for args in arguments]
    results = []
    for future, args in zip(futures, arguments):
        while True:
            progress.check()
            try:
                results.append(future.result(timeout=POLL_S))
                break
            except FutureTimeout:
                progress.check()
            except Cancelled:
                raise
            except Exception:       # noqa: BLE001 - this process finds out why
                results.append(function(*args))
                break
    return results


def prefetch_operations(objects) -> int:
    """`prefetch` the core calls of those of `objects` that have one (finishing and rest
    operations); one that cannot say its call is left to its own recompute, which reports why."""
    calls = []
    for obj in objects:
        proxy = getattr(obj, "Proxy", None)
        if hasattr(proxy, "prefetch_call"):
            try:
                calls.append(proxy.prefetch_call(obj))
            except Exception:       # noqa: BLE001 - the recompute raises it in the op's own words
                continue
    return prefetch(calls)
