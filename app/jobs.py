"""Background jobs for the editor: progress, cancel, results delivered on the UI thread.

A job is any core function of the form ``fn(progress, cancel) -> result`` (mesh export,
predict, dataset generation, a high-resolution render). Jobs run one at a time on a single
worker thread, so a GL context a job creates (EGL, via ``sdfcore.render.gl_context``) stays
current on that thread; the window's own context stays on the UI thread. ``poll()`` runs the
finished jobs' callbacks on the UI thread.

A job that can end early with a usable result (image to model's "until I stop it") also has a
``stop`` event, which is not a cancel: cancel discards the result, stop keeps the best so far.
``Latest`` carries a job's intermediate results (a live preview) to the UI thread.
"""
from __future__ import annotations

import queue
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from sdfcore.jobs import CancelToken, Cancelled

QUEUED, RUNNING, DONE, FAILED, CANCELLED = "queued", "running", "done", "failed", "cancelled"


@dataclass
class Job:
    name: str
    fn: Callable[[Callable[[float, str], None], CancelToken], Any]
    on_done: Optional[Callable[["Job"], None]] = None
    status: str = QUEUED
    fraction: float = 0.0
    message: str = ""
    result: Any = None
    error: Optional[str] = None
    cancel_token: CancelToken = field(default_factory=CancelToken)
    stop: Optional[threading.Event] = None      # set: finish now and keep the best result so far
    started: float = 0.0
    finished: float = 0.0
    _delivered: bool = False

    def progress(self, fraction: float, message: str = "") -> None:
        self.fraction = min(max(float(fraction), 0.0), 1.0)
        self.message = message

    def cancel(self) -> None:
        self.cancel_token.cancel()

    @property
    def active(self) -> bool:
        return self.status in (QUEUED, RUNNING)

    @property
    def seconds(self) -> float:
        end = self.finished or time.monotonic()
        return end - self.started if self.started else 0.0


class JobRunner:
    def __init__(self):
        self.jobs: list[Job] = []
        self._queue: "queue.Queue[Job]" = queue.Queue()
        self._thread: Optional[threading.Thread] = None

    def submit(self, name: str, fn, on_done=None, stop: Optional[threading.Event] = None) -> Job:
        job = Job(name, fn, on_done, stop=stop)
        self.jobs.append(job)
        self._queue.put(job)
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._work, name="sdfnet-jobs", daemon=True)
            self._thread.start()
        return job

    def _work(self) -> None:
        while True:
            # the thread lives as long as the editor: a GL context a job made current here
            # must find the same thread next time
            job = self._queue.get()
            if job.cancel_token.is_set():
                job.status, job.finished = CANCELLED, time.monotonic()
                continue
            job.status, job.started = RUNNING, time.monotonic()
            try:
                job.result = job.fn(job.progress, job.cancel_token)
                job.status = DONE
                job.fraction = 1.0
            except Cancelled:
                job.status = CANCELLED
            except Exception as e:  # noqa: BLE001 - any failure is shown to the user
                job.status = FAILED
                job.error = f"{type(e).__name__}: {e}"
                job.message = traceback.format_exc(limit=3)
            job.finished = time.monotonic()

    @property
    def busy(self) -> bool:
        return any(j.active for j in self.jobs)

    def poll(self) -> list[Job]:
        """Run callbacks of jobs that finished since the last poll (on the caller's thread)."""
        done = []
        for job in self.jobs:
            if not job.active and not job._delivered:
                job._delivered = True
                done.append(job)
                if job.on_done is not None:
                    job.on_done(job)
        return done

    def wait(self, timeout: float = 30.0) -> None:
        """Block until every job has finished (tests and the scripted mode)."""
        end = time.monotonic() + timeout
        while self.busy and time.monotonic() < end:
            time.sleep(0.01)

    def clear_finished(self) -> None:
        self.jobs = [j for j in self.jobs if j.active or not j._delivered]


class Latest:
    """The newest value a worker thread offers, taken by the UI thread once per frame.

    Only the newest counts (a preview a frame never showed is stale), so one slot under a lock
    is enough: the worker never waits for the UI, and the UI never sees a half-written value."""

    def __init__(self):
        self._lock = threading.Lock()
        self._value: Any = None
        self._fresh = False
        self.offered = 0                 # how many values were offered in all (tests, status)

    def offer(self, value) -> None:
        with self._lock:
            self._value, self._fresh = value, True
            self.offered += 1

    def take(self):
        """The value offered since the last take, or None."""
        with self._lock:
            value, fresh = self._value, self._fresh
            self._value, self._fresh = None, False
        return value if fresh else None
