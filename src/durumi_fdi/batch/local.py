"""Run batch tasks on a local pool of spawned worker processes, surviving worker crashes.

``concurrent.futures.ProcessPoolExecutor`` marks the whole pool broken when one worker dies (a segfault in
a native library, ``os._exit``, the OOM killer), and every task in flight fails with it. Here at most
``workers`` tasks are in flight, so the tasks in flight when the pool broke are exactly the suspects. Each
suspect is then re-run alone in its own process, where its exit code is known: a log that kills its
process again is reported failed with that exit code; an innocent one completes. A new pool takes the
remaining logs. The cost of a crash is one pool restart plus one solo run per task that was in flight.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as wait_connections
from typing import Any

from durumi_fdi.batch.task import Task, failed_summary, run_task

START_METHOD = "spawn"  # fork is unsafe with threads (polars, zstd) and differs across platforms
THREAD_VARS = ("POLARS_MAX_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def run_local(tasks: Sequence[Task], workers: int) -> Iterator[dict[str, Any]]:
    """Run ``tasks`` on ``workers`` processes; yield each log's summary as it finishes (completion order).

    ``workers == 0`` runs the tasks one after another in this process (for debugging: a crash then
    ends the batch).
    """
    if workers <= 0:
        for t in tasks:
            yield run_task(t)
        return
    ctx = mp.get_context(START_METHOD)
    pending = deque(tasks)
    with _thread_budget(workers):
        while pending:
            suspects = yield from _pool_until_broken(pending, workers, ctx)
            if suspects:
                yield from _run_alone(suspects, workers, ctx)


@contextlib.contextmanager
def _thread_budget(workers: int) -> Iterator[None]:
    """Give each worker process its share of the CPUs for polars and BLAS thread pools.

    Without it every worker's polars CSV reader uses all CPUs, and N workers oversubscribe them N times.
    Set in this process's environment while the workers are spawned (they inherit it); variables the
    user has set are left alone.
    """
    share = str(max(1, usable_cpus() // workers))
    added = [k for k in THREAD_VARS if k not in os.environ]
    os.environ.update({k: share for k in added})
    try:
        yield
    finally:
        for k in added:
            os.environ.pop(k, None)


def usable_cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _pool_until_broken(pending: deque[Task], workers: int, ctx: Any) -> Iterator[dict[str, Any]]:
    """Feed ``pending`` to one pool; on a worker death return the tasks that were in flight."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_ignore_interrupt)
    inflight: dict[Future, Task] = {}
    suspects: list[Task] = []
    broken = False
    try:

        def refill() -> bool:
            """Keep ``workers`` tasks in flight; False if the pool turns out broken."""
            while pending and len(inflight) < workers:
                t = pending.popleft()
                try:
                    inflight[pool.submit(run_task, t)] = t
                except BrokenProcessPool:  # a worker died since the last completion
                    pending.appendleft(t)
                    return False
            return True

        broken = not refill()
        while inflight:
            # once broken, every task in flight fails with the pool (or had just finished): collect all
            done = wait(inflight).done if broken else wait(inflight, return_when=FIRST_COMPLETED)[0]
            finished = [(inflight.pop(fut), fut) for fut in done]
            broken = broken or any(isinstance(f.exception(), BrokenProcessPool) for _, f in finished)
            if not broken:
                broken = not refill()  # before the results are journaled, so no worker waits on that
            for t, fut in finished:
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    suspects.append(t)
                elif exc is not None:  # the task could not be sent or its result not returned
                    yield failed_summary(t, f"task error: {type(exc).__name__}: {exc}")
                else:
                    yield fut.result()
            if broken and not inflight:
                return suspects
        return suspects
    except BaseException:  # Ctrl-C in this process, or the consumer stopped: do not wait for running logs
        _terminate_workers(pool)
        raise
    finally:
        pool.shutdown(wait=not broken and not inflight, cancel_futures=True)


def _terminate_workers(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's processes now (their outputs are atomic: at worst a stray temporary file remains).

    Python < 3.14 has no public call for this; the pool's process table is read defensively.
    """
    procs = getattr(pool, "_processes", None) or {}
    for proc in list(procs.values()):
        with contextlib.suppress(Exception):
            proc.terminate()


def _run_alone(tasks: list[Task], workers: int, ctx: Any) -> Iterator[dict[str, Any]]:
    """Run each task in its own process (up to ``workers`` at a time); a death fails only that task."""
    queue = deque(tasks)
    running: dict[Connection, tuple[Any, Task]] = {}
    try:
        while queue or running:
            while queue and len(running) < workers:
                t = queue.popleft()
                recv, send = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_solo_entry, args=(send, t), daemon=True,
                                   name=f"durumi-fdi-solo-{t.name}")
                proc.start()
                send.close()  # the child holds the only write end: EOF on our side means it is gone
                running[recv] = (proc, t)
            for conn in wait_connections(list(running)):
                proc, t = running.pop(conn)  # type: ignore[index]
                try:
                    result = conn.recv()
                except EOFError:
                    result = None
                conn.close()
                proc.join()
                yield result if result is not None else failed_summary(t, crash_message(proc.exitcode))
    finally:
        for proc, _ in running.values():
            proc.terminate()
            proc.join()


def _ignore_interrupt() -> None:
    """Workers leave Ctrl-C (SIGINT to the whole process group) to the batch process, which stops feeding
    them; a task being interrupted must not be journaled as a failed log."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _solo_entry(conn: Connection, task: Task) -> None:
    _ignore_interrupt()
    try:
        conn.send(run_task(task))
    finally:
        conn.close()


def crash_message(exitcode: int | None) -> str:
    """Words for a worker process that died while running a log's task."""
    if exitcode is not None and exitcode < 0:
        try:
            how = f"was killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            how = f"was killed by signal {-exitcode}"
    else:
        how = f"exited with code {exitcode}"
    return f"the worker process {how} while processing this log (it did so again when run alone)"
