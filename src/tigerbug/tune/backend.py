"""Where `tigerbug tune` runs its evaluations: a process pool on this machine (every core by
default) or an existing Dask distributed cluster (``scheduler='tcp://host:8786'``).

Both give the same interface (``Backend``): ``submit(fn, arg)`` returns a handle, ``as_completed``
yields ``(handle, result)`` in the order the evaluations finish, ``first_completed`` waits for the
first of some handles to finish (the study's steady state), ``cancel()`` drops what has not
started and ``close()`` releases the workers. Local workers ignore SIGINT (Ctrl-C in a terminal
reaches the whole process group): the study decides what a Ctrl-C means, the workers only finish
the walk they are on.

A Dask worker must be able to import ``tigerbug`` (the same workspace sourced on every machine):
start each with one thread per process, since a walk is CPU-bound Python, e.g.

    dask scheduler --port 8786
    dask worker tcp://HOST:8786 --nworkers $(nproc) --nthreads 1
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
from typing import Any, Callable, Iterable, Iterator, Protocol, Sequence


class Backend(Protocol):
    workers: int
    description: str

    def submit(self, fn: Callable[[Any], Any], arg: Any) -> Any: ...

    def as_completed(self, handles: Iterable[Any]) -> Iterator[tuple[Any, Any]]: ...

    def first_completed(self, handles: Sequence[Any]) -> tuple[Any, Any]: ...

    def running(self) -> list[Any]: ...

    def cancel(self) -> None: ...

    def close(self) -> None: ...


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def cpu_count() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:          # pragma: no cover - not Linux
        return os.cpu_count() or 1


class SerialBackend:
    """The walks one after another in this process (no parallelism: measurements per core, tests,
    debugging). A Ctrl-C interrupts the walk being run."""

    workers = 1
    description = '1 walk at a time in this process'

    def __init__(self):
        self._queue: dict[int, tuple] = {}
        self._next = 0

    def submit(self, fn, arg) -> int:
        self._next += 1
        self._queue[self._next] = (fn, arg)
        return self._next

    def as_completed(self, handles) -> Iterator[tuple[int, Any]]:
        for h in list(handles):
            job = self._queue.pop(h, None)
            if job is not None:
                yield h, job[0](job[1])

    def first_completed(self, handles) -> tuple[int, Any]:
        """Runs the first of ``handles`` (in the order given) and returns it."""
        for h, result in self.as_completed(handles):
            return h, result
        raise ValueError('first_completed: none of the handles is queued')

    def running(self) -> list[int]:
        return []

    def cancel(self) -> None:
        self._queue.clear()

    def close(self) -> None:
        self.cancel()


class LocalBackend:
    """A process pool of ``workers`` processes (default: every core)."""

    def __init__(self, workers: int | None = None):
        self.workers = int(workers or cpu_count())
        if self.workers < 1:
            raise ValueError('workers must be at least 1')
        ctx = multiprocessing.get_context('forkserver')
        ctx.set_forkserver_preload(['tigerbug.tune.evaluate'])
        self._pool = cf.ProcessPoolExecutor(self.workers, mp_context=ctx, initializer=_ignore_sigint)
        self._pending: set[cf.Future] = set()
        self.description = f'{self.workers} local worker process{"es" if self.workers != 1 else ""}'

    def submit(self, fn, arg) -> cf.Future:
        fut = self._pool.submit(fn, arg)
        self._pending.add(fut)
        return fut

    def as_completed(self, handles) -> Iterator[tuple[cf.Future, Any]]:
        for fut in cf.as_completed(list(handles)):
            self._pending.discard(fut)
            if fut.cancelled():
                continue
            yield fut, fut.result()

    def first_completed(self, handles) -> tuple[cf.Future, Any]:
        return _first_done(cf.wait(handles, return_when=cf.FIRST_COMPLETED)[0], handles, self._pending)

    def cancel(self) -> None:
        for fut in self._pending:
            fut.cancel()

    def running(self) -> list[cf.Future]:
        """Submitted, not cancelled, not yet collected."""
        return [f for f in self._pending if not f.cancelled()]

    def close(self) -> None:
        self.cancel()
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskBackend:
    """Evaluations on a running Dask distributed scheduler (``tcp://host:port``)."""

    def __init__(self, scheduler: str, timeout: float = 30.0):
        try:
            from distributed import Client
        except ImportError as exc:          # pragma: no cover - pinned in requirements.txt
            raise RuntimeError('--scheduler needs Dask distributed (pip install distributed)') from exc
        try:
            self._client = Client(scheduler, timeout=timeout, set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise RuntimeError(f'cannot reach the Dask scheduler {scheduler}: {exc}') from exc
        info = self._client.scheduler_info()
        self.workers = max(1, sum(w.get('nthreads', 1) for w in info.get('workers', {}).values()))
        self.description = (f'Dask scheduler {scheduler} ({len(info.get("workers", {}))} workers, '
                            f'{self.workers} threads)')
        self._pending: set = set()

    def submit(self, fn, arg):
        fut = self._client.submit(fn, arg, pure=False)
        self._pending.add(fut)
        return fut

    def as_completed(self, handles):
        from distributed import as_completed
        for fut in as_completed(list(handles), loop=self._client.loop):
            self._pending.discard(fut)
            if fut.cancelled():
                continue
            yield fut, fut.result()

    def first_completed(self, handles):
        from distributed import as_completed
        finished = as_completed(list(handles), loop=self._client.loop)
        try:
            for fut in finished:
                if not fut.cancelled():
                    self._pending.discard(fut)
                    return fut, fut.result()
        finally:
            finished.clear()            # stop watching the others
        raise ValueError('first_completed: every handle was cancelled')

    def running(self) -> list:
        return [f for f in self._pending if not f.cancelled()]

    def cancel(self) -> None:
        if self._pending:
            self._client.cancel(list(self._pending))
            self._pending.clear()

    def close(self) -> None:
        self.cancel()
        self._client.close()


def _first_done(done, handles: Sequence[Any], pending: set) -> tuple[Any, Any]:
    """Of the finished futures ``done``, the first in the order of ``handles`` that was not
    cancelled, with its result (an exception the walk raised is raised here)."""
    for fut in handles:
        if fut in done and not fut.cancelled():
            pending.discard(fut)
            return fut, fut.result()
    raise ValueError('first_completed: every finished handle was cancelled')


def make_backend(workers: int | None = None, scheduler: str | None = None) -> Backend:
    if scheduler:
        return DaskBackend(scheduler)
    return LocalBackend(workers)


__all__ = ['Backend', 'SerialBackend', 'LocalBackend', 'DaskBackend', 'make_backend', 'cpu_count']
