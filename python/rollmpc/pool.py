"""The local worker pool that `montecarlo` and `validate` share: results in job order, and an
interrupted run (Ctrl-C, SIGTERM, a dead parent) leaves no worker behind.

- Workers ignore SIGINT (the parent decides) and ask the kernel for SIGTERM when their parent dies
  (Linux ``prctl(PR_SET_PDEATHSIG)``): a ``kill -9`` of the parent still ends them.
- In the parent, SIGTERM is turned into an exception while the pool runs; on any interruption the
  workers are terminated, the jobs not started are cancelled, and :class:`Interrupted` carries the
  results that were finished, so the caller can keep them.
"""
from __future__ import annotations

import ctypes
import os
import signal
import threading
from concurrent.futures import ProcessPoolExecutor

PR_SET_PDEATHSIG = 1


class Interrupted(Exception):
    """The pool was stopped by a signal; ``rows`` holds the finished results (job order),
    ``signum`` the signal (SIGINT or SIGTERM)."""

    def __init__(self, rows: list, signum: int):
        super().__init__(f"interrupted by signal {signum}")
        self.rows = rows
        self.signum = signum


class _Terminated(Exception):
    pass


def _on_sigterm(signum, frame):
    raise _Terminated()


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a forked worker inherits the parent's SIGTERM handler: it must die on SIGTERM instead
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):   # not Linux: the parent's own cleanup still applies
        pass
    if os.getppid() == 1:               # the parent died before prctl took effect
        os._exit(1)


def pool_map(fn, jobs: list, workers: int = 1, progress=None) -> list:
    """fn over jobs, in this process when workers <= 1, else on that many processes (never more
    than jobs); progress() after each result. Raises :class:`Interrupted` on Ctrl-C or SIGTERM."""
    workers = min(workers, len(jobs))
    rows: list = []
    done: list = []
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGTERM, _on_sigterm) if main else None
    try:
        if workers <= 1:
            for j in jobs:
                rows.append(fn(j))
                if progress:
                    progress()
            return rows
        ex = ProcessPoolExecutor(max_workers=workers, initializer=_worker_init)
        futures = []
        try:
            futures = [ex.submit(fn, j) for j in jobs]
            for f in futures:
                rows.append(f.result())
                if progress:
                    progress()
        except BaseException:
            done = [f.result() for f in futures if f.done() and not f.cancelled() and f.exception() is None]
            for p in list(getattr(ex, "_processes", {}).values()):
                p.terminate()
            # wait for the pool's manager thread: with its workers gone it ends at once, and an
            # unjoined one races the interpreter's exit (a traceback from concurrent.futures'
            # atexit hook writing to a closed pipe)
            ex.shutdown(wait=True, cancel_futures=True)
            raise
        ex.shutdown()
        return rows
    except KeyboardInterrupt:
        raise Interrupted(done or rows, signal.SIGINT) from None
    except _Terminated:
        raise Interrupted(done or rows, signal.SIGTERM) from None
    finally:
        if main:
            signal.signal(signal.SIGTERM, old)


DASK_TIMEOUT = 10.0   # s: how long a Dask scheduler may take to answer before the run is refused


def dask_client(scheduler: str):
    """A connected Dask client of ``scheduler``; OSError naming it where it does not answer
    within DASK_TIMEOUT (ImportError naming the extra without distributed)."""
    try:
        from distributed import Client
    except ImportError as e:
        raise ImportError("a Dask scheduler needs the 'dask' extra: pip install 'rollmpc[dask]'") from e
    try:
        return Client(scheduler, timeout=DASK_TIMEOUT)
    except (OSError, TimeoutError) as e:
        raise OSError(f"Dask scheduler {scheduler!r} did not answer within {DASK_TIMEOUT:g} s ({e})") from None


def dask_map(fn, jobs: list, scheduler: str, progress=None) -> list:
    """fn over jobs on the Dask scheduler at ``scheduler`` (``pip install 'rollmpc[dask]'``),
    results in job order, progress() after each. A scheduler that does not answer within
    DASK_TIMEOUT: OSError naming it (nothing has run)."""
    client = dask_client(scheduler)
    from distributed import as_completed
    with client:
        futures = client.map(fn, jobs, pure=False)
        if progress is not None:
            for _ in as_completed(futures):
                progress()
        return client.gather(futures)
