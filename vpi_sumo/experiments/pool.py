"""The one worker pool: N processes, each holding one ``EpisodeRunner`` (libsumo runs one simulation per
process), used by sweeps, buffer collection and the benchmark.

- Workers are started with the ``spawn`` method (no forked libsumo state) and exit when the parent dies, by any
  signal: Linux delivers SIGKILL to them (``PR_SET_PDEATHSIG``), and a worker whose pipe to the parent closes
  stops at its next task.
- Each worker runs one task at a time, so the parent knows which task a worker was running when it died (a crash
  inside SUMO): that task is retried once in a fresh worker, then reported through ``on_crash``; the dead worker
  is replaced, so the pool keeps its N workers and the other tasks never notice.
- A job is a module-level function ``job(runner, item) -> result``; results arrive as they finish, with the
  item's index.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from vpi_sumo.errors import InputError
from vpi_sumo.experiments.config import ExperimentConfig

#: how often a task that killed its worker is tried again before it is reported as a crash
CRASH_RETRIES = 1
_PR_SET_PDEATHSIG = 1


def _die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this process when its parent exits (elsewhere the closed pipe stops the worker)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)


def _worker_main(conn: Connection, config: ExperimentConfig, parent_pid: int) -> None:
    _die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    try:
        import cv2  # noqa: PLC0415

        cv2.setNumThreads(1)  # one worker per core already: OpenCV's own thread pool would only contend
        from vpi_sumo.experiments.episode import EpisodeRunner  # noqa: PLC0415

        runner = EpisodeRunner(config)
    except BaseException:
        conn.send(("init_error", traceback.format_exc()))
        return
    conn.send(("ready", None))
    try:
        while True:
            try:
                message = conn.recv()
            except (EOFError, OSError):
                break  # the parent is gone
            if message is None:
                break
            index, job, item = message
            try:
                conn.send(("done", (index, job(runner, item))))
            except BaseException:  # a job's own failure is its caller's to report; never kill the worker
                conn.send(("failed", (index, traceback.format_exc())))
    finally:
        runner.close()
    # nothing is left to save (every task's files are closed, its result sent): skip the interpreter's
    # teardown of torch, OpenCV and SUMO modules, which the parent would otherwise wait for at every sweep's end
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


@dataclass
class _Worker:
    process: Any
    conn: Connection
    task: tuple[int, Any] | None = None


def check_workers(workers: object) -> int:
    """A worker count is a whole number >= 1 (checked before anything is written)."""
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers!r}")
    return workers


class WorkerCrash(Exception):
    """A task killed its worker process on every try (e.g. a crash inside SUMO)."""


class Executor:
    """What the sweep needs of an executor: ``imap(job, items, on_crash)`` yielding (index, result) as episodes
    finish (``job(runner, item)`` runs where a runner lives); ``map`` and the crash reporting come with it."""

    def imap(self, job: Callable[[Any, Any], Any], items: Iterable[Any],
             on_crash: Callable[[Any, str], Any] | None = None) -> Iterator[tuple[int, Any]]:
        raise NotImplementedError

    @staticmethod
    def _failure(on_crash: Callable[[Any, str], Any] | None, item: Any, reason: str) -> Any:
        if on_crash is None:
            raise WorkerCrash(reason)
        return on_crash(item, reason)

    def map(self, job: Callable[[Any, Any], Any], items: list[Any],
            on_crash: Callable[[Any, str], Any] | None = None) -> list[Any]:
        """``imap`` collected in item order."""
        results: dict[int, Any] = dict(self.imap(job, items, on_crash))
        return [results[i] for i in range(len(items))]


class EpisodePool(Executor):
    """``workers`` processes each holding an ``EpisodeRunner(config)``; use as a context manager."""

    def __init__(self, config: ExperimentConfig, workers: int) -> None:
        self.config = config
        self.size = check_workers(workers)
        self._ctx = mp.get_context("spawn")
        self._workers: list[_Worker] = []
        self._unready: list[_Worker] = []

    def __enter__(self) -> EpisodePool:
        """Start the workers and return at once: they import and load while the caller goes on (a sweep's
        pre-flight overlaps their start-up); the first ``imap`` waits until every one is ready."""
        self._workers = [self._start() for _ in range(self.size)]
        self._unready = list(self._workers)
        return self

    def _ready(self) -> None:
        while self._unready:
            self._await_ready(self._unready.pop(0))

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _start(self) -> _Worker:
        parent, child = self._ctx.Pipe()
        process = self._ctx.Process(target=_worker_main, args=(child, self.config, os.getpid()), daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent)

    @staticmethod
    def _await_ready(worker: _Worker) -> None:
        try:
            kind, detail = worker.conn.recv()
        except (EOFError, OSError):
            kind, detail = "init_error", f"worker process exited with code {worker.process.exitcode}"
        if kind != "ready":
            raise RuntimeError(f"a worker process could not start: {detail}")

    def _replace(self, dead: _Worker) -> _Worker:
        dead.conn.close()
        dead.process.join(timeout=1.0)
        fresh = self._start()
        self._await_ready(fresh)
        self._workers[self._workers.index(dead)] = fresh
        return fresh

    def close(self) -> None:
        for worker in self._workers:
            try:
                worker.conn.send(None)
            except (OSError, ValueError):
                pass
        for worker in self._workers:
            worker.process.join(timeout=5.0)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join()
            worker.conn.close()
        self._workers, self._unready = [], []

    def imap(self, job: Callable[[Any, Any], Any], items: Iterable[Any],
             on_crash: Callable[[Any, str], Any] | None = None) -> Iterator[tuple[int, Any]]:
        """(index, result) of ``job(runner, item)`` for every item, in completion order.

        A job that raises gives ``on_crash(item, traceback)`` (or raises); a task whose worker dies is retried
        ``CRASH_RETRIES`` times in a fresh worker, then gives ``on_crash(item, reason)``.
        """
        self._ready()
        pending = deque(enumerate(items))
        crashes: dict[int, int] = {}
        idle = list(self._workers)
        busy: dict[Connection, _Worker] = {}
        while pending or busy:
            while pending and idle:
                worker = idle.pop()
                task = pending.popleft()
                try:
                    worker.conn.send((task[0], job, task[1]))
                except (BrokenPipeError, OSError):  # it died while idle: a fresh one takes the task
                    worker = self._replace(worker)
                    worker.conn.send((task[0], job, task[1]))
                worker.task = task
                busy[worker.conn] = worker
            sentinels = {w.process.sentinel: w for w in busy.values()}
            for ready in wait([*busy, *sentinels]):
                worker = busy.get(ready) if isinstance(ready, Connection) else sentinels.get(ready)
                if worker is None or worker.conn not in busy:
                    continue  # already handled through its other handle
                index, item = worker.task  # type: ignore[misc]
                try:
                    kind, payload = worker.conn.recv()
                except (EOFError, OSError):
                    kind, payload = "crashed", None
                del busy[worker.conn]
                worker.task = None
                if kind == "done":
                    idle.append(worker)
                    yield payload
                elif kind == "failed":
                    idle.append(worker)
                    yield index, self._failure(on_crash, item, payload[1])
                else:
                    worker.process.join(timeout=5.0)  # the pipe closes before the process is reaped
                    code = worker.process.exitcode
                    idle.append(self._replace(worker))
                    crashes[index] = crashes.get(index, 0) + 1
                    if crashes[index] <= CRASH_RETRIES:
                        pending.appendleft((index, item))
                    else:
                        reason = f"the worker process died during this episode (exit code {code}, e.g. a crash " \
                                 "inside SUMO)"
                        yield index, self._failure(on_crash, item, reason)

