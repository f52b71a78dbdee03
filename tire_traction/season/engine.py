"""Where a season's bags are scored: in this process (``jobs=1``), on a local pool of worker
processes, or on a running Dask ``distributed`` scheduler.

**Local pool.** ``jobs`` worker processes (forked where the platform has ``fork``, so they
start with the package imported; else spawned, each importing once), each scoring one bag at
a time and keeping its solved models between bags (:func:`~.work.solved_models`).  The pool
hands a bag to a worker only when the worker is free, so it always knows which bag each
worker has: a worker that dies (kill -9, out of memory, a crash in a C extension) fails
that bag alone ("worker process died ... while scoring it"), a new worker takes its place,
and the other bags go on.  Workers ignore SIGINT: Ctrl-C reaches the season's process,
which stops them (SIGTERM, then SIGKILL after 5 s).

**Dask.** ``distributed.Client(scheduler)``; one task per bag (``client.submit`` of
:func:`~.work.score_bag`, not retried: a bag that kills its worker is failed by the
scheduler with KilledWorker and reported), results taken as they complete.  The workers read
the bags from the paths given (a shared filesystem) and must be able to import
``tire_traction`` (the same version: it is part of the cache key).

``on_result(index, result)`` is called in this process for every bag as soon as its result
is in (the season caches it there at once).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import uuid
from collections import deque
from multiprocessing.connection import wait
from typing import Callable, Sequence, Tuple

from .work import BagTask, score_bag

__all__ = ["default_jobs", "open_client", "run_season", "worker_died", "SchedulerError"]

_STOP_TIMEOUT_S = 5.0


class SchedulerError(Exception):
    """The Dask scheduler cannot be reached or used (a usage error of ``--scheduler``)."""


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def worker_died(bag: str, why: str) -> dict:
    """The result of a bag whose worker died (transient: not cached, tried again next time)."""
    from .work import failure_result
    out = failure_result(None, f"{bag}: {why} while scoring it")
    out["transient"] = True
    return out


def _worker_loop(conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        i, task = msg
        conn.send((i, score_bag(task)))


def _context():
    methods = mp.get_all_start_methods()
    return mp.get_context("fork" if "fork" in methods else "spawn")


def _exit_reason(code) -> str:
    if code is not None and code < 0:
        try:
            name = signal.Signals(-code).name
        except ValueError:
            name = f"signal {-code}"
        return f"worker process died ({name})"
    return f"worker process exited (code {code})"


def _run_pool(tasks: Sequence[Tuple[int, BagTask]], jobs: int, on_result,
              on_start=None) -> None:
    ctx = _context()
    queue = deque(tasks)
    busy = {}           # conn -> (process, (index, task))

    def start():
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker_loop, args=(child,), daemon=True,
                           name="tire-traction-season-worker")
        proc.start()
        child.close()
        if on_start is not None:
            on_start(proc.pid)
        return parent, proc

    def give(conn, proc):
        if queue:
            item = queue.popleft()
            conn.send(item)
            busy[conn] = (proc, item)
            return True
        try:
            conn.send(None)
        except OSError:
            pass
        conn.close()
        proc.join(_STOP_TIMEOUT_S)
        return False

    try:
        for _ in range(min(jobs, len(queue))):
            give(*start())
        while busy:
            sentinels = {proc.sentinel: conn for conn, (proc, _) in busy.items()}
            ready = wait(list(busy) + list(sentinels))
            for r in ready:
                conn = sentinels.get(r, r)
                if conn not in busy:
                    continue
                proc, (i, task) = busy[conn]
                result = None
                if conn.poll():
                    try:
                        j, result = conn.recv()
                    except (EOFError, OSError):
                        result = None
                if result is not None:
                    del busy[conn]
                    on_result(i, result)
                    give(conn, proc)
                    continue
                if r is conn or not proc.is_alive():
                    proc.join(_STOP_TIMEOUT_S)
                    del busy[conn]
                    conn.close()
                    on_result(i, worker_died(task.bag, _exit_reason(proc.exitcode)))
                    if queue:
                        give(*start())
    finally:
        for conn, (proc, _) in list(busy.items()):
            if proc.is_alive():
                proc.terminate()
            proc.join(_STOP_TIMEOUT_S)
            if proc.is_alive():
                proc.kill()
                proc.join(_STOP_TIMEOUT_S)
            conn.close()


def open_client(scheduler: str, timeout_s: float = 10.0):
    """A ``distributed.Client`` to the running scheduler at ``scheduler``; SchedulerError
    when the packages are missing or it cannot be reached within ``timeout_s`` [s]."""
    try:
        from distributed import Client
    except ImportError as exc:
        raise SchedulerError(f"--scheduler needs the dask and distributed packages "
                             f"(pip install 'tire_traction[season]'): {exc}") from None
    try:
        return Client(scheduler, timeout=timeout_s, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise SchedulerError(f"--scheduler {scheduler}: cannot connect: {exc}") from None


def _run_dask(tasks, client, on_result) -> None:
    from distributed import as_completed
    futures = {}
    tag = uuid.uuid4().hex[:12]          # keys unique to this call
    try:
        for i, task in tasks:
            fut = client.submit(score_bag, task, pure=False, retries=0,
                                key=f"tire-traction-season-{tag}-{i}")
            futures[fut] = (i, task)
        for fut in as_completed(list(futures), loop=client.loop):
            i, task = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:      # KilledWorker, a worker that cannot import us, ...
                name = type(exc).__name__
                why = ("Dask worker died" if name == "KilledWorker"
                       else f"Dask task failed ({name}: {exc})")
                result = worker_died(task.bag, why)
            on_result(i, result)
    finally:                             # interrupted: nothing left running for us
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)


def run_season(tasks: Sequence[Tuple[int, BagTask]], on_result: Callable[[int, dict], None],
               jobs: int = 1, client=None, on_start=None) -> None:
    """Score ``tasks`` ((index, :class:`~.work.BagTask`)), calling ``on_result(index,
    result)`` as each finishes: on the Dask cluster of ``client`` (:func:`open_client`), in
    this process (``jobs == 1``), or on a local pool of ``jobs`` processes (``on_start(pid)``
    for each worker started)."""
    tasks = list(tasks)
    if not tasks:
        return
    if client is not None:
        _run_dask(tasks, client, on_result)
    elif jobs <= 1:
        for i, task in tasks:
            on_result(i, score_bag(task))
    else:
        _run_pool(tasks, jobs, on_result, on_start)
