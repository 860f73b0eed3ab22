"""How the drives of a campaign are run: one after the other in this process, on a local
process pool (``concurrent.futures``), or on a Dask distributed cluster.

An executor hands a :class:`~ssmr_cli.campaign.grid.Job` (a resolved drive config) in and
gets an :class:`Outcome` back, with the run folder in the campaign's output folder; nothing
else crosses it. Each drive is written into a temporary folder (``output_dir/.incoming/``,
or a worker's own temporary folder whose files are then sent to the client) and renamed into
``output_dir`` only when it has ended, so the output never holds a half-written run folder.
A drive cut short by Ctrl-C is moved to ``output_dir/.attempts/`` instead: it did not finish.

The scheduling, retries and cancellation are the engines' own (``ProcessPoolExecutor``;
Dask's futures, ``retries`` and rescheduling of the tasks of a lost worker).
"""

from __future__ import annotations

import multiprocessing
import os
import queue
import signal
import tempfile
import threading
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, wait
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from ssmr_cli.campaign.grid import Job
from ssmr_cli.config.campaign import ClusterConfig
from ssmr_cli.drive.loop import Terminated, drive
from ssmr_cli.errors import ConfigError, LinkError, SsmrError

#: temporary run folders, renamed into output_dir when their drive has ended
INCOMING = ".incoming"
#: run folders that are not the campaign's result: drives cut short, superseded failures
ATTEMPTS = ".attempts"


@dataclass(frozen=True)
class Outcome:
    """How one job ended. ``run``: its folder's name in output_dir (None: no run folder,
    e.g. the robot could not be opened, or the drive was cut short and set aside)."""

    ended: str
    exit_code: int
    message: str
    rows: int = 0
    run: str | None = None

    @property
    def interrupted(self) -> bool:
        return self.ended == "interrupted"


@dataclass(frozen=True)
class Status:
    """The state of the drives handed to an executor (for a progress display)."""

    total: int
    done: int
    failed: int
    running: int
    elapsed_s: float

    @property
    def remaining_s(self) -> float | None:
        """Elapsed time per finished drive times the drives left; None before the first."""
        finished = self.done + self.failed
        if finished == 0:
            return None
        return self.elapsed_s / finished * (self.total - finished)


#: called in the caller's thread as each job ends
OnOutcome = Callable[[Job, Outcome], None]
OnStatus = Callable[[Status], None]


@dataclass(frozen=True)
class Interruption:
    """The campaign was stopped (Ctrl-C: exit code 130; SIGTERM/SIGHUP: 128 + signal)."""

    exit_code: int
    message: str


class Executor(Protocol):
    def run(self, jobs: Sequence[Job], on_outcome: OnOutcome,
            on_status: OnStatus | None = None) -> Interruption | None:
        """Run ``jobs``; None if all ran, else why the rest did not."""
        ...


# ---- one job, wherever it runs ---------------------------------------------------------

def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) and SIGTERM/SIGHUP back until the block is done, then act on
    them as the handlers in place before would have (bookkeeping that must not be cut in
    two: a rename and its index entry). Outside the main thread it does nothing."""
    if not _in_main_thread():
        yield
        return
    caught: list[int] = []
    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    old = {s: signal.getsignal(s) for s in sigs}

    def hold(signum: int, frame: object) -> None:
        caught.append(signum)

    for s in sigs:
        signal.signal(s, hold)
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for signum in caught:
            handler = old[signal.Signals(signum)]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL and signum == signal.SIGINT:
                raise KeyboardInterrupt
            elif handler == signal.SIG_DFL:
                raise Terminated(signum)


@contextmanager
def _interruptible() -> Iterator[None]:
    """In a pool worker (which ignores Ctrl-C while idle): Ctrl-C interrupts the drive."""
    if not _in_main_thread() or signal.getsignal(signal.SIGINT) != signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _set_aside(folder: Path, out: Path) -> None:
    """Move a run folder that is not a campaign result to ``out/.attempts/``."""
    attempts = out / ATTEMPTS
    attempts.mkdir(exist_ok=True)
    target = attempts / f"{folder.name}-{uuid.uuid4().hex[:8]}"
    os.rename(folder, target)


def _place(staged: Path, out: Path, ended: str) -> str | None:
    """Rename the ended run folder ``staged`` into ``out`` (an interrupted one into
    ``out/.attempts``); returns its name in ``out``, or None if set aside."""
    if ended == "interrupted":
        _set_aside(staged, out)
        return None
    target = out / staged.name
    if target.exists():  # the campaign chose a free name; someone else has taken it since
        _set_aside(staged, out)
        raise FileExistsError(f"{target} appeared during the drive; the run was moved to "
                              f"{out / ATTEMPTS}")
    os.rename(staged, target)
    return staged.name


def _drive(job: Job, staging: Path) -> tuple[Outcome, Path | None]:
    """Drive ``job`` into ``staging``; the outcome (without ``run``) and the run folder.
    A config or link error before the run folder is an outcome, not an exception; any
    other exception is the engine's to retry."""
    try:
        with _interruptible():
            res = drive(job.config, staging=staging)
    except KeyboardInterrupt:  # before the drive loop's own handler was in place
        return Outcome("interrupted", 130, "interrupted by the user (Ctrl-C)"), None
    except Terminated as exc:
        return Outcome("interrupted", 128 + exc.signum, f"terminated by {exc}"), None
    except SsmrError as exc:
        return Outcome("error", exc.exit_code, str(exc)), None
    return Outcome(res.ended, res.exit_code, res.message, res.rows), res.path


def run_job(job: Job, staging_root: Path | str | None = None) -> Outcome:
    """Drive ``job`` in a fresh folder under ``staging_root`` (default
    ``output_dir/.incoming``, which must be on output_dir's file system) and rename the run
    folder into output_dir when it has ended."""
    if _STOPPED is not None and _STOPPED.is_set():
        return Outcome("interrupted", 130, "not started: the campaign was stopped")
    out = Path(job.config.output_dir)
    staging = Path(staging_root) if staging_root is not None else out / INCOMING
    staging = staging / uuid.uuid4().hex
    staging.mkdir(parents=True)
    try:
        outcome, folder = _drive(job, staging)
        with deferred_interrupts():
            run = _place(folder, out, outcome.ended) if folder is not None else None
        return Outcome(outcome.ended, outcome.exit_code, outcome.message, outcome.rows, run)
    finally:
        with suppress(OSError):
            staging.rmdir()  # empty unless the placing failed (then left for the next start)


#: a run folder as files: path relative to the folder -> content
Files = dict[str, bytes]


def drive_and_send(job: Job) -> tuple[Outcome, str | None, Files]:
    """On a worker without the client's file system: drive into a temporary folder and
    return the outcome, the run folder's name and its files (then deleted here)."""
    with tempfile.TemporaryDirectory(prefix="ssmr-drive-") as tmp:
        outcome, folder = _drive(job, Path(tmp))
        files: Files = {}
        if folder is not None:
            for f in sorted(folder.rglob("*")):
                if f.is_file():
                    files[f.relative_to(folder).as_posix()] = f.read_bytes()
        return outcome, folder.name if folder is not None else None, files


def receive(job: Job, outcome: Outcome, name: str | None, files: Files) -> Outcome:
    """On the client: write a run folder sent by :func:`drive_and_send` into
    ``output_dir/.incoming`` and rename it into output_dir."""
    if name is None:
        return outcome
    out = Path(job.config.output_dir)
    staging = out / INCOMING / uuid.uuid4().hex
    folder = staging / name
    folder.mkdir(parents=True)
    for rel, data in files.items():
        path = folder / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    with deferred_interrupts():
        run = _place(folder, out, outcome.ended)
    with suppress(OSError):
        staging.rmdir()
    return Outcome(outcome.ended, outcome.exit_code, outcome.message, outcome.rows, run)


def _failed(exc: BaseException) -> Outcome:
    return Outcome("error", 1, f"{type(exc).__name__}: {exc}")


class _StopSignal(BaseException):
    def __init__(self, exit_code: int, message: str) -> None:
        super().__init__(message)
        self.exit_code, self.message = exit_code, message


@contextmanager
def _stop_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP stop the campaign like Ctrl-C (main thread only)."""
    if not _in_main_thread():
        yield
        return

    def stop(signum: int, frame: object) -> None:
        name = signal.Signals(signum).name
        raise _StopSignal(128 + signum, f"terminated by {name}")

    old = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    for s in old:
        signal.signal(s, stop)
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


# ---- in this process ---------------------------------------------------------------------

class InProcessExecutor:
    """One drive after the other in this process (``--workers 1``)."""

    def run(self, jobs: Sequence[Job], on_outcome: OnOutcome,
            on_status: OnStatus | None = None) -> Interruption | None:
        t0 = time.monotonic()
        done = failed = 0
        try:
            with _stop_signals():  # between drives; during one, the drive loop's own
                for job in jobs:
                    if on_status is not None:
                        on_status(Status(len(jobs), done, failed, 1, time.monotonic() - t0))
                    outcome = run_job(job)
                    if outcome.interrupted:
                        return Interruption(outcome.exit_code, outcome.message)
                    on_outcome(job, outcome)
                    if outcome.ended == "completed":
                        done += 1
                    else:
                        failed += 1
        except _StopSignal as exc:
            return Interruption(exc.exit_code, exc.message)
        if on_status is not None:
            on_status(Status(len(jobs), done, failed, 0, time.monotonic() - t0))
        return None


# ---- a local process pool ----------------------------------------------------------------

#: set in a pool worker: the campaign was stopped, so a job handed over already is not started
_STOPPED: Any = None


def init_worker(stopped: Any) -> None:
    """A pool worker's set-up; ``stopped``: the pool's stop event (multiprocessing.Event)."""
    global _STOPPED
    _STOPPED = stopped
    # idle, a worker ignores Ctrl-C (the campaign decides); during a drive it interrupts it
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # one core per worker, the pool being the parallelism: torch (the learned estimator,
    # imported when a drive needs it) reads this when it is imported
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class PoolExecutor:
    """Drives on ``workers`` local processes (``concurrent.futures.ProcessPoolExecutor``).

    Ctrl-C (or SIGTERM/SIGHUP) cancels the drives not started, interrupts the running ones
    (their folders are set aside) and keeps every finished one."""

    def __init__(self, workers: int, grace_s: float = 30.0) -> None:
        self.workers = workers
        self.grace_s = grace_s

    def run(self, jobs: Sequence[Job], on_outcome: OnOutcome,
            on_status: OnStatus | None = None) -> Interruption | None:
        method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() \
            else "spawn"
        ctx = multiprocessing.get_context(method)
        if method == "forkserver":  # imported once, in the server every worker forks from
            ctx.set_forkserver_preload(["ssmr_cli.campaign.executors",
                                        "ssmr_cli.robot.sim_backend",
                                        "ssmr_cli.estimation.oracle",
                                        "ssmr_cli.campaign.worker_preload"])
        t0 = time.monotonic()
        counts = {"done": 0, "failed": 0}
        stopped = ctx.Event()
        pool = ProcessPoolExecutor(max_workers=max(1, min(self.workers, len(jobs))),
                                   mp_context=ctx,
                                   initializer=init_worker, initargs=(stopped,))
        futures: dict[Future[Outcome], Job] = {}
        interruption: Interruption | None = None

        def settle(fut: Future[Outcome]) -> None:
            job = futures.pop(fut, None)
            if job is None:  # settled already
                return
            if fut.cancelled():
                return
            try:
                outcome = fut.result()
            except BaseException as exc:  # a worker that died, an unexpected error
                outcome = _failed(exc)
            if outcome.interrupted:
                return
            counts["done" if outcome.ended == "completed" else "failed"] += 1
            on_outcome(job, outcome)

        def status() -> None:
            if on_status is not None:
                running = min(self.workers, sum(f.running() for f in futures))
                on_status(Status(len(jobs), counts["done"], counts["failed"], running,
                                 time.monotonic() - t0))

        try:
            with _stop_signals():
                try:
                    ended: queue.SimpleQueue[Future[Outcome]] = queue.SimpleQueue()
                    for job in jobs:
                        fut = pool.submit(run_job, job)
                        futures[fut] = job
                        fut.add_done_callback(ended.put)  # O(1) a drive, not a scan
                    shown = 0.0
                    while futures:
                        with suppress(queue.Empty):
                            fut = ended.get(timeout=0.5)
                            with deferred_interrupts():
                                settle(fut)
                        if time.monotonic() - shown > 0.2 or not futures:
                            status()
                            shown = time.monotonic()
                except KeyboardInterrupt:
                    interruption = Interruption(130, "interrupted by the user (Ctrl-C)")
                except _StopSignal as exc:
                    interruption = Interruption(exc.exit_code, exc.message)
            if interruption is not None:
                with deferred_interrupts():  # a second Ctrl-C must not lose finished drives
                    stopped.set()  # a job a worker has taken but not started stays undone
                    self._stop(pool, futures, settle)
            status()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        return interruption

    def _stop(self, pool: ProcessPoolExecutor, futures: dict[Future[Outcome], Job],
              settle: Callable[[Future[Outcome]], None]) -> None:
        for fut in list(futures):
            fut.cancel()  # those not started
        for child in multiprocessing.active_children():  # the running drives end themselves
            with suppress(OSError):
                os.kill(child.pid or 0, signal.SIGINT)
        done, not_done = wait(list(futures), timeout=self.grace_s)
        for fut in done:
            settle(fut)
        if not_done:  # a drive that does not end: its worker is stopped
            for child in multiprocessing.active_children():
                child.terminate()


# ---- Dask distributed --------------------------------------------------------------------

def import_distributed() -> Any:
    """``distributed``, or a one-line ConfigError saying what to install."""
    try:
        import distributed
    except ImportError:
        raise ConfigError("cluster: Dask is not installed; install the extra with "
                          "pip install 'ssmr[cluster]' (dask and distributed)") from None
    return distributed


class DaskExecutor:
    """Drives as tasks on a Dask distributed cluster (an existing scheduler).

    Each drive is one task with Dask's ``retries``; the tasks of a worker lost mid-drive are
    rescheduled by Dask on another worker. Ctrl-C cancels the tasks not finished and keeps
    every finished one (a task already running on a worker runs to its end there; with
    ``files: shared`` its folder appears in output_dir and the next run indexes it)."""

    def __init__(self, cluster: ClusterConfig) -> None:
        self.cluster = cluster

    def _client(self, distributed: Any) -> Any:
        address = self.cluster.address
        try:
            return distributed.Client(address, timeout=self.cluster.connect_timeout_s,
                                      set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise LinkError(f"cluster.address: cannot connect to the Dask scheduler at "
                            f"{address}: {exc}") from None

    def run(self, jobs: Sequence[Job], on_outcome: OnOutcome,
            on_status: OnStatus | None = None) -> Interruption | None:
        distributed = import_distributed()
        client = self._client(distributed)
        shared = self.cluster.files == "shared"
        t0 = time.monotonic()
        counts = {"done": 0, "failed": 0}
        interruption: Interruption | None = None
        try:
            threads = max(1, sum(client.nthreads().values()))
            futures: dict[Any, Job] = {}
            for job in jobs:
                fn: Callable[..., Any] = run_job if shared else drive_and_send
                key = f"ssmr-drive-{job.config.name}-{uuid.uuid4().hex[:8]}"
                fut = client.submit(fn, job, key=key, retries=self.cluster.retries, pure=False)
                futures[fut] = job

            def settle(fut: Any) -> None:
                job = futures.pop(fut)
                if fut.status == "cancelled":
                    return
                try:
                    result = fut.result()
                    outcome = result if shared else receive(job, *result)
                except Exception as exc:  # retries exhausted, KilledWorker, no file space
                    outcome = _failed(exc)
                fut.release()
                if outcome.interrupted:
                    return
                counts["done" if outcome.ended == "completed" else "failed"] += 1
                on_outcome(job, outcome)

            def status() -> None:
                if on_status is not None:
                    on_status(Status(len(jobs), counts["done"], counts["failed"],
                                     min(threads, len(futures)), time.monotonic() - t0))

            ready = distributed.as_completed(list(futures), loop=client.loop)
            with _stop_signals():
                try:
                    while not ready.is_empty():
                        batch = ready.next_batch(block=False) if ready.has_ready() else []
                        for fut in batch:
                            with deferred_interrupts():
                                settle(fut)
                        status()
                        if not batch:
                            time.sleep(0.1)
                except KeyboardInterrupt:
                    interruption = Interruption(130, "interrupted by the user (Ctrl-C)")
                except _StopSignal as exc:
                    interruption = Interruption(exc.exit_code, exc.message)
            if interruption is not None:
                with deferred_interrupts():
                    finished = [f for f in futures if f.status == "finished"]
                    client.cancel([f for f in futures if f.status != "finished"])
                    for fut in finished:
                        settle(fut)
                status()
        finally:
            client.close()
        return interruption
