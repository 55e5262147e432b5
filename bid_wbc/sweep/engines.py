"""Where the runs of a sweep execute: a local process pool (default) or Dask distributed.

Both take tasks (:class:`bid_wbc.sweep.spec.RunTask`) and a run function (a module-level
function task -> outcome dict, :func:`bid_wbc.sweep.runner.execute` by default) and yield
``(task, outcome)`` as runs finish.  A run's outcome does not depend on the engine or on the
order (each run is seeded by its task; the reference runs are deterministic), so a table
sorted by run id is the same row for row.

Failures become outcomes with status "error":

* the run itself fails or takes longer than its time budget: the worker reports it
  (:func:`bid_wbc.sweep.runner.execute` checks the budget every 100 ticks);
* the local pool also stops a worker that stays silent past the budget (``1.2 * budget + 5 s``:
  a run stuck inside a C call) and replaces a worker that died (a crash, ``os._exit``, the OOM
  killer), recording its exit code;
* under Dask a task whose worker died is an error once the scheduler gives it up
  (``KilledWorker``; the local cluster of ``--dask-local`` gives each worker one task at a
  time and retries a task once, a remote scheduler uses its own
  ``distributed.scheduler.allowed-failures``, 3 by default, and may also fail a task that
  was only queued on the dying worker).  The Dask engine relies on the run's own budget
  check: a run stuck inside one C call is not stopped.

Ctrl-C is the sweep's to handle: the local pool's workers ignore SIGINT, and the worker
processes of ``--dask-local`` are started with SIGINT blocked (they inherit the mask), so a
Ctrl-C stops the sweep with one line and no worker tracebacks.
"""
from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import re
import signal
import time
import uuid
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import wait
from typing import Callable, Iterable, Iterator

from ..errors import ConfigError
from .runner import execute
from .spec import RunTask

RunFn = Callable[[RunTask], dict]
HARD_KILL_FACTOR, HARD_KILL_GRACE = 1.2, 5.0
"""The local pool stops a worker silent for ``factor * budget + grace`` [s]."""
CONNECT_TIMEOUT = "10s"
"""How long the Dask engine tries to reach a scheduler."""
MAX_STARTUP_DEATHS = 3
"""Workers that may die before their first task before the pool gives up (an environment in
which this package cannot be imported would otherwise respawn them forever)."""
SCHEDULER_ADDRESS = re.compile(r"^(?:(tcp|tls|ws|wss|ucx)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9._-]+)"
                               r":(\d{1,5})$")
"""A Dask scheduler address: ``[PROTOCOL://]HOST:PORT`` (tcp by default)."""


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _worker_main(conn) -> None:
    """A pool worker: reports ready, then runs (function, task) messages until None.  Ctrl-C is
    the parent's to handle (it stops the workers), so a worker ignores SIGINT."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn.send(("ready", os.getpid()))
    while True:
        try:
            message = conn.recv()
        except EOFError:
            return
        if message is None:
            return
        fn, task = message
        conn.send(("done", fn(task)))


@dataclass
class _Slot:
    process: multiprocessing.Process
    conn: object
    ready: bool = False
    task: RunTask | None = None
    started: float = 0.0


class LocalEngine:
    """``workers`` persistent worker processes (spawned: a clean interpreter that imports this
    package from the same ``sys.path``), each running one task at a time; a worker silent for
    ``1.2 * budget + hard_kill_grace`` [s] is stopped.

    Like every ``multiprocessing`` "spawn" user, a script that runs a sweep needs the
    ``if __name__ == "__main__":`` guard (the workers import the main module).
    """

    name = "local"

    def __init__(self, workers: int | None = None, hard_kill_grace: float = HARD_KILL_GRACE):
        self.workers = default_workers() if workers is None else workers
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ConfigError("--workers", workers, "an integer >= 1")
        self.hard_kill_grace = hard_kill_grace
        self._ctx = multiprocessing.get_context("spawn")

    def describe(self) -> dict:
        return {"engine": "local", "workers": self.workers}

    def check(self) -> None:
        """Nothing to check before a local sweep."""

    def _start(self) -> _Slot:
        parent, child = self._ctx.Pipe()
        process = self._ctx.Process(target=_worker_main, args=(child,), daemon=True)
        process.start()
        child.close()
        return _Slot(process, parent)

    @staticmethod
    def _stop(slot: _Slot, kill: bool = False) -> int | None:
        if kill and slot.process.is_alive():
            slot.process.kill()
        slot.process.join(timeout=10)
        slot.conn.close()
        return slot.process.exitcode

    def map(self, tasks: Iterable[RunTask], fn: RunFn = execute) -> Iterator[tuple[RunTask, dict]]:
        pending = deque(tasks)
        if not pending:
            return
        slots = [self._start() for _ in range(min(self.workers, len(pending)))]
        startup_deaths = 0
        try:
            while pending or any(s.task is not None for s in slots):
                for slot in slots:
                    if slot.ready and slot.task is None and pending:
                        slot.task, slot.started = pending.popleft(), time.perf_counter()
                        slot.conn.send((fn, slot.task))
                timeout = self._next_deadline(slots)
                ready = wait([s.conn for s in slots], timeout=timeout)
                for i, slot in enumerate(slots):
                    finished = None
                    if slot.conn in ready:
                        try:
                            kind, payload = slot.conn.recv()
                        except (EOFError, OSError):
                            code = self._stop(slot, kill=True)
                            if not slot.ready:
                                startup_deaths += 1
                                if startup_deaths > MAX_STARTUP_DEATHS:
                                    raise RuntimeError(
                                        f"sweep workers die while starting (exit code {code}): "
                                        "can they import bid_wbc (PYTHONPATH)?")
                            finished = slot.task, {"status": "error", "reason":
                                                   f"worker died (exit code {code})"}
                            slots[i] = self._start()
                        else:
                            if kind == "ready":
                                slot.ready = True
                            else:
                                finished, slot.task = (slot.task, payload), None
                    elif slot.task is not None and self._overdue(slot):
                        self._stop(slot, kill=True)
                        budget = slot.task.settings.time_budget
                        finished = slot.task, {"status": "error", "reason":
                                               f"time budget of {budget:g} s exceeded (the worker "
                                               "did not answer and was stopped)"}
                        slots[i] = self._start()
                    if finished is not None and finished[0] is not None:
                        yield finished
        finally:
            for slot in slots:
                try:
                    slot.conn.send(None)
                except (OSError, ValueError):
                    pass
            for slot in slots:
                if slot.task is not None:
                    self._stop(slot, kill=True)
                else:
                    slot.process.join(timeout=2)
                    self._stop(slot, kill=True)

    def _limit(self, task: RunTask) -> float:
        return HARD_KILL_FACTOR * task.settings.time_budget + self.hard_kill_grace

    def _overdue(self, slot: _Slot) -> bool:
        return time.perf_counter() - slot.started > self._limit(slot.task)

    def _next_deadline(self, slots) -> float:
        now = time.perf_counter()
        left = [s.started + self._limit(s.task) - now for s in slots if s.task is not None]
        return max(0.05, min(left)) if left else 1.0


def check_scheduler_address(address) -> str:
    """``address`` as ``[PROTOCOL://]HOST:PORT`` (protocol tcp, tls, ws, wss or ucx; port 1 to
    65535), else a ConfigError naming ``--scheduler``."""
    match = SCHEDULER_ADDRESS.match(address) if isinstance(address, str) else None
    if match is None or not 1 <= int(match.group(3)) <= 65535:
        raise ConfigError("--scheduler", address, "a Dask scheduler address "
                          "[PROTOCOL://]HOST:PORT, e.g. tcp://10.0.0.5:8786 (protocol tcp, tls, "
                          "ws, wss or ucx; port 1 to 65535)")
    return address


@contextlib.contextmanager
def _sigint_blocked():
    """SIGINT blocked in this thread for the block: the threads and processes started in it
    inherit the mask (a Ctrl-C meanwhile is delivered when the block ends)."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not POSIX
        yield
        return
    # started now: starting it later in a thread unblocks SIGINT there (CPython's
    # resource_tracker.ensure_running does SIG_UNBLOCK, not a restore)
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class DaskEngine:
    """Dask distributed: a running scheduler (``address`` "tcp://HOST:PORT") or a local cluster
    of ``local_workers`` single-threaded worker processes on 127.0.0.1."""

    name = "dask"

    def __init__(self, address: str | None = None, local_workers: int | None = None):
        if (address is None) == (local_workers is None):
            raise ConfigError("--scheduler", address, "give a scheduler address or "
                              "--dask-local N, not both")
        if local_workers is not None and (isinstance(local_workers, bool) or
                                          not isinstance(local_workers, int) or local_workers < 1):
            raise ConfigError("--dask-local", local_workers, "an integer >= 1")
        if address is not None:
            check_scheduler_address(address)
        self.address, self.local_workers = address, local_workers

    def describe(self) -> dict:
        info = {"engine": "dask"}
        if self.address:
            info["scheduler"] = self.address
        else:
            info["local_workers"] = self.local_workers
        return info

    def check(self) -> None:
        """Fail (ConfigError naming ``--scheduler``) when no scheduler answers at the address;
        called before anything is written."""
        if self.address is not None:
            client, _ = self._client()
            client.close()

    def _client(self):
        import dask
        from distributed import Client, LocalCluster

        if self.address is not None:
            try:
                return Client(self.address, timeout=CONNECT_TIMEOUT), None
            except (OSError, ValueError, TypeError) as exc:
                reason = " ".join(str(exc).split()) or type(exc).__name__
                raise ConfigError("--scheduler", self.address,
                                  f"no Dask scheduler answers there ({reason})") from None
        # one task at a time per worker (saturation 1.0); a task that was on a worker when it
        # died is retried once (the scheduler may count a task that only waited there), so the
        # task that kills its worker fails on its second death and the others still run.  The
        # cluster's threads and worker processes start with SIGINT blocked: Ctrl-C is this
        # process's.
        with dask.config.set({"distributed.scheduler.allowed-failures": 1,
                              "distributed.scheduler.worker-saturation": 1.0}), _sigint_blocked():
            # no dashboard; the scheduler's HTTP server (health, metrics) still starts, on a
            # free port: on its default 8787 a second cluster on the machine prints a warning.
            # The cluster's own logs are silenced, CRITICAL too: a worker whose heartbeat meets
            # the closing scheduler logs an ERROR with a traceback, and a scheduler closed by
            # Ctrl-C while it sends a result logs a CRITICAL "Closed comm" one (both seen on a
            # loaded machine); a task's failure or a worker's death reaches the sweep as its row.
            cluster = LocalCluster(n_workers=self.local_workers, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                   silence_logs=logging.CRITICAL + 1)
            return Client(cluster), cluster

    def map(self, tasks: Iterable[RunTask], fn: RunFn = execute) -> Iterator[tuple[RunTask, dict]]:
        from distributed import as_completed

        tasks = list(tasks)
        if not tasks:
            return
        client, cluster = self._client()
        token = uuid.uuid4().hex[:8]
        try:
            futures = {}
            for task in tasks:
                future = client.submit(fn, task, key=f"bid-sweep-{token}-{task.run_id}",
                                       pure=False, retries=0)
                futures[future.key] = (future, task)
            for future in as_completed([f for f, _ in futures.values()]):
                task = futures[future.key][1]
                if future.status == "finished":
                    outcome = future.result()
                else:
                    exc = future.exception()
                    name = type(exc).__name__
                    what = "worker died" if name == "KilledWorker" else "task failed"
                    outcome = {"status": "error", "reason": f"{what} ({name}: {exc})"}
                future.release()
                yield task, outcome
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
