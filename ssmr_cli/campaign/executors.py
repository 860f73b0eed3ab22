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

import gc
import multiprocessing
import os
import queue
import signal
import sys
import tempfile
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import yaml

from ssmr_cli.campaign.grid import Job
from ssmr_cli.config.campaign import ClusterConfig
from ssmr_cli.drive.loop import Terminated, drive
from ssmr_cli.errors import ConfigError, LinkError, SsmrError
from ssmr_cli.runs.schema import META_FILE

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


#: the signals a new pool process must not act on before :func:`init_worker` has set its own
#: handlers: a forked process starts with the campaign's (Ctrl-C would end it in
#: multiprocessing's start-up, with a traceback of its own)
_FORK_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextmanager
def _signals_blocked() -> Iterator[None]:
    """Block :data:`_FORK_SIGNALS` in this thread for the block (the pool forks its
    processes, and starts its manager thread, in its first ``submit``): a process forked
    meanwhile starts with them blocked and unblocks them in :func:`init_worker`, once its
    own handlers are set; one sent to this process meanwhile is acted on after the block."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _FORK_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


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


def shutdown_pool(pool: ProcessPoolExecutor, timeout_s: float = 10.0) -> None:
    """``pool.shutdown(wait=True, cancel_futures=True)``, also after a Ctrl-C that came while
    the pool started its manager thread: ``Thread.start()`` waits for the new thread to say
    it runs, a KeyboardInterrupt can end that wait first, and ``shutdown`` then finds a
    thread it "cannot join before it is started" (RuntimeError) although it starts a moment
    later. Wait for it (up to ``timeout_s``) and shut down again."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            pool.shutdown(wait=True, cancel_futures=True)
            return
        except RuntimeError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.01)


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
#: set in a pool worker: where it says which job it starts (name, pid), so that the campaign
#: knows which drive a worker that dies was running
_STARTED: Any = None


def init_worker(stopped: Any, started: Any = None) -> None:
    """A pool worker's set-up; ``stopped``: the pool's stop event (multiprocessing.Event);
    ``started``: a multiprocessing queue told each job's name and this process's id."""
    global _STOPPED, _STARTED
    _STOPPED, _STARTED = stopped, started
    # idle, a worker ignores Ctrl-C (the campaign decides); during a drive it interrupts it
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # a forked worker has the campaign's handlers (SIGTERM/SIGHUP stop the campaign): idle, a
    # worker ends on them, as the pool expects of the processes it stops; during a drive the
    # drive loop's own handlers end the drive first
    for s in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)
    # blocked by the campaign while it forked this process (_signals_blocked); one that came
    # meanwhile is acted on now, by the handlers above (a pending signal is not inherited)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _FORK_SIGNALS)
    # one core per worker, the pool being the parallelism: torch (the learned estimator,
    # imported when a drive needs it) reads this when it is imported
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    torch = sys.modules.get("torch")
    if torch is not None:  # a forked worker: the campaign's torch, set to one thread already
        torch.set_num_threads(1)


def start_method() -> str:
    """How the local pool starts its processes: ``fork`` on Linux, a copy of the campaign's
    process once it has warmed up (imports, compiled kernels, torch and the learned
    estimator's checkpoint: ~2-5 s of CPU a process, then no start-up at all per worker);
    elsewhere (macOS, where fork is unsafe with its system libraries, and Windows) the
    forkserver, or spawn."""
    methods = multiprocessing.get_all_start_methods()
    if sys.platform.startswith("linux") and "fork" in methods:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def warm_up_for(jobs: Sequence[Job]) -> None:
    """Load in this process what the drives of ``jobs`` need before their first cycle: the
    simulator's and the drive's compiled kernels (numba's cache) and, if one uses the
    learned estimator, each checkpoint (read once without torch, kept by
    :func:`~ssmr_cli.estimation.online.load_checkpoint_once`). A forked pool worker inherits
    all of it. A checkpoint that cannot be loaded is left to its drives, whose outcome says
    why (as without this warm-up)."""
    from ssmr_cli.campaign.grid import uses_checkpoint
    from ssmr_cli.drive.loop import warm_up as warm_up_drive
    from ssmr_cli.sim.physics_kernels import warm_up as warm_up_sim

    warm_up_sim()
    warm_up_drive()
    paths = dict.fromkeys(str(Path(str(j.config.controller.estimator.checkpoint)).expanduser()
                              .absolute()) for j in jobs
                          if uses_checkpoint(j.config) and j.config.controller.estimator.checkpoint)
    if not paths:
        return
    from ssmr_cli.estimation.online import load_checkpoint_once

    # a checkpoint the torch-free reader cannot take is read with torch: then with one
    # thread, so that no OpenMP pool exists for a fork to copy broken (the drives' estimator
    # is the compiled engine; the pool is the parallelism)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    for path in paths:
        with suppress(SsmrError, OSError):
            load_checkpoint_once(path, frozen=True)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


def _pool_job(job: Job) -> Outcome:
    """:func:`run_job` in a pool worker, saying first which job this process runs."""
    if _STARTED is not None and not (_STOPPED is not None and _STOPPED.is_set()):
        _STARTED.put((job.config.name, os.getpid()))
    return run_job(job)


def _warm_worker() -> int:
    """Run once in each pool worker as the pool starts (while the campaign plans its grid):
    what every learned drive's first cycle would otherwise wait for in each worker (the
    learned estimator's modules, without torch)."""
    import ssmr_cli.estimation.fast
    import ssmr_cli.estimation.online  # noqa: F401

    return os.getpid()


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


#: ``ssmr campaign``'s :attr:`PoolExecutor.min_pool_s`: a pool of one forked process costs
#: about 0.02-0.03 s of wall time (the fork, the pool's threads, the results sent back, the
#: stop; benchmarks/bench_campaign.py), so a second core pays once the drives left take a
#: few times that on one; the first drive's time is only an estimate of the others' (scaled
#: by :func:`drive_cost`), hence the margin: never slower than one worker comes first
MIN_POOL_S = 0.2


#: what a drive that runs the learned estimator costs beside an SMC drive of the same
#: simulated length (its networks, every cycle: about 6 times, 1.6 against 0.25 ms of CPU
#: per simulated second on this machine's grid of benchmarks/bench_campaign.py); only the
#: order of a pool's drives and the first drive's estimate of the rest use it
LEARNED_COST = 6.0


def drive_cost(job: Job) -> float:
    """A drive's expected cost, in SMC-seconds: its simulated duration, times
    :data:`LEARNED_COST` when its controller runs the learned estimator."""
    controller = job.config.controller
    learned = controller.kind != "smc" and controller.estimator.kind == "learned"
    return job.config.manoeuvre.duration_s * (LEARNED_COST if learned else 1.0)


def balanced(jobs: Sequence[Job]) -> list[Job]:
    """The drives in the order a pool shares them best. The pool's processes take them from
    the front and this process from the back, and the two meet somewhere in the middle; so
    both ends start with the costliest drives and the cheapest are in the middle (the
    longest first, from both ends): the last drives of both processes are the shortest, and
    neither waits long for the other at the end. Ties keep the grid's order."""
    ranked = sorted(jobs, key=drive_cost, reverse=True)
    return ranked[0::2] + ranked[1::2][::-1]


#: the memory one drive's process takes at most (RSS of a pool worker after a learned SMC-SS
#: drive, torch loaded: ~0.2 GB; measured with benchmarks/bench_campaign.py --part cpu)
WORKER_BYTES = 300 * 2**20


def _available_bytes() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def worker_cap(requested: int) -> tuple[int, str | None]:
    """``requested`` local workers, or as many as this machine can run at once (one a core,
    and :data:`WORKER_BYTES` each in the memory available) if fewer; with a sentence saying
    so when capped (None if not)."""
    cores = default_workers()
    avail = _available_bytes()
    by_memory = max(1, avail // WORKER_BYTES) if avail is not None else requested
    cap = max(1, min(cores, by_memory))
    if requested <= cap:
        return requested, None
    mem = (f", {avail / 2**30:.1f} GB of memory available at ~{WORKER_BYTES / 2**30:.1f} GB a "
           "worker" if avail is not None else "")
    return cap, (f"--workers {requested}: this machine runs at most {cap} at once "
                 f"({cores} core(s){mem}); using {cap}")


def _placed(job: Job) -> Outcome | None:
    """The outcome of ``job`` if its run folder is in output_dir already (its worker placed
    it and was then stopped with a broken pool, before the result came back)."""
    folder = Path(job.config.output_dir) / str(job.config.name)
    try:
        meta = yaml.load((folder / META_FILE).read_text(encoding="utf-8"),
                         Loader=yaml.CSafeLoader if hasattr(yaml, "CSafeLoader")
                         else yaml.SafeLoader)
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    if not isinstance(meta, dict) or meta.get("ended") in (None, "running"):
        return None
    return Outcome(str(meta["ended"]), int(meta.get("exit_code") or 0),
                   str(meta.get("message") or ""), int(meta.get("rows") or 0), folder.name)


def _exit_cause(process: Any) -> str:
    """How a pool process ended (``killed by SIGKILL``, ``exit code 1``), as far as known."""
    if process is not None:
        with suppress(Exception):
            process.join(timeout=2.0)  # its exit status may not be in yet
    code = getattr(process, "exitcode", None)
    if isinstance(code, int) and code < 0:
        with suppress(ValueError):
            return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}" if code is not None else "died"


class PoolExecutor:
    """Drives on ``workers`` local processes: this one and ``workers - 1`` pool processes
    (``concurrent.futures.ProcessPoolExecutor``). Every drive is handed to the pool at once;
    its processes take them from the front, this one takes its own from the back (cancelled
    in the pool before a process took them), so no process waits for another between drives.

    On Linux the pool's processes are forked from this one once it has loaded what the drives
    need (:func:`warm_up_for`), so they start at once, with no start-up of their own;
    elsewhere this process drives from the start while the pool's processes start
    (forkserver, imports, compiled-code cache) and join when ready, and :meth:`start` starts
    the pool early (while the campaign plans).

    A pool process that dies (``kill -9``, out of memory) costs only the drive it ran: the
    pool is started again and that drive driven again, once; dying twice, it is failed with
    the cause. Ctrl-C (or SIGTERM/SIGHUP) cancels the drives not started,
    interrupts the running ones (their folders are set aside) and keeps every finished one."""

    def __init__(self, workers: int, grace_s: float = 30.0, drive_here: bool = True,
                 min_pool_s: float = 0.0) -> None:
        self.workers = workers
        self.grace_s = grace_s
        #: drive in this process too (False: the pool's processes only)
        self.drive_here = drive_here
        #: with drive_here: this process drives one drive first, and starts the pool only if
        #: that drive's time times the drives left is at least this (s): below it, starting
        #: and stopping the pool would cost about what a second core saves (0: always a pool)
        self.min_pool_s = min_pool_s
        #: told once what the pool did not do and why (a line for the user), if set
        self.on_note: Callable[[str], None] | None = None
        self._pool: ProcessPoolExecutor | None = None
        self._ctx: Any = None
        self._stopped: Any = None
        self._started: Any = None
        self._processes: dict[int, Any] = {}
        self._frozen = False  # gc.freeze() called by start(), undone by close()
        self._unlaunched = 0  # the pool's submits that may still start a process
        #: the drives the pool's processes run or ran in this :meth:`run`: name -> pid
        self.running: dict[str, int] = {}
        #: how the pool's processes start (:func:`start_method`)
        self.method = start_method()

    @property
    def children(self) -> int:
        return max(1, self.workers - 1) if self.drive_here else self.workers

    def start(self, jobs: int | None = None) -> None:
        """Start the pool's processes now (in the background) for ``jobs`` drives (None:
        not known yet), so that their start-up overlaps what this process does next."""
        if self._pool is not None:
            return
        n = self.children if jobs is None else max(1, min(self.children, jobs))
        if self._ctx is None:
            method = self.method
            self._ctx = multiprocessing.get_context(method)
            if method == "forkserver":  # imported once, in the server every worker forks from
                self._ctx.set_forkserver_preload(["ssmr_cli.campaign.executors",
                                                  "ssmr_cli.robot.sim_backend",
                                                  "ssmr_cli.estimation.oracle",
                                                  "ssmr_cli.campaign.worker_preload"])
            self._stopped = self._ctx.Event()
            self._started = self._ctx.Queue()
        if self.method == "fork":
            # what this process holds now is kept, in both processes, out of the cyclic
            # collector's sight until close(): a collection touches every object it tracks,
            # so each process would copy every page the fork shares (copy on write) and the
            # drives of two processes would take ~10 % more CPU than those of one
            gc.freeze()
            self._frozen = True
        self._pool = ProcessPoolExecutor(max_workers=n, mp_context=self._ctx,
                                         initializer=init_worker,
                                         initargs=(self._stopped, self._started))
        # with fork the first submit starts every process, else each submit one, up to n
        self._unlaunched = 1 if self.method == "fork" else n
        if self.method != "fork":  # every process started now, each warming itself up
            for _ in range(n):
                self._submit(_warm_worker)
        self._snapshot()

    def _submit(self, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        """``submit`` to the pool; one that may start a pool process (with fork the first
        starts them all) does so with Ctrl-C and SIGTERM/SIGHUP blocked
        (:func:`_signals_blocked`)."""
        assert self._pool is not None
        if self._unlaunched <= 0:
            return self._pool.submit(fn, *args)
        with _signals_blocked():
            fut = self._pool.submit(fn, *args)
        self._unlaunched -= 1
        return fut

    def _snapshot(self) -> None:
        """Keep the pool's process objects: after the pool broke, their exit codes say how
        a worker died."""
        procs = getattr(self._pool, "_processes", None) or {}
        self._processes.update(procs)

    def _shutdown(self) -> None:
        if self._pool is not None:
            shutdown_pool(self._pool)
            self._pool = None

    def run(self, jobs: Sequence[Job], on_outcome: OnOutcome,
            on_status: OnStatus | None = None) -> Interruption | None:
        t0 = time.monotonic()
        counts = {"done": 0, "failed": 0}
        pending: deque[Job] = deque(balanced(jobs) if self.drive_here else jobs)
        futures: dict[Future[Outcome], Job] = {}
        running_here: list[Job] = []
        runs_on = self.running = {}  # job name -> pid of the worker that took it
        deaths: dict[str, int] = {}  # job name -> times its worker died under it
        interruption: Interruption | None = None
        ended: queue.SimpleQueue[Future[Outcome]] = queue.SimpleQueue()
        broken = [False]
        lost: list[Job] = []  # the drives of a broken pool, to be judged by recover()

        def note_started() -> None:
            while True:
                try:
                    name, pid = self._started.get_nowait()
                except (queue.Empty, OSError, ValueError, EOFError):
                    return
                runs_on[name] = pid
                self._snapshot()

        def record(job: Job, outcome: Outcome) -> None:
            counts["done" if outcome.ended == "completed" else "failed"] += 1
            on_outcome(job, outcome)

        def settle(fut: Future[Outcome]) -> None:
            job = futures.pop(fut, None)
            if job is None:  # settled already
                return
            if fut.cancelled():  # never started: cancelled by a stop, or a broken pool's
                if broken[0]:
                    lost.append(job)
                return
            try:
                outcome = fut.result()
            except BrokenProcessPool:
                broken[0] = True
                lost.append(job)  # judged once the broken pool's processes have ended
                return
            except BaseException as exc:  # an unexpected error
                outcome = _failed(exc)
            if outcome.interrupted:
                return
            record(job, outcome)

        def status() -> None:
            if on_status is not None:
                running = min(self.children, sum(f.running() for f in futures)) + \
                    len(running_here)
                on_status(Status(len(jobs), counts["done"], counts["failed"], running,
                                 time.monotonic() - t0))

        def top_up() -> None:
            """Hand the pool every drive of the list: its processes take them from the front,
            one running and the next one each, without waiting for this process (which may
            be in a drive of its own); this process takes its drives from the back
            (:func:`steal`)."""
            if self._pool is None:
                self.start(len(pending))
            assert self._pool is not None
            while pending:
                job = pending.popleft()
                fut = self._submit(_pool_job, job)
                futures[fut] = job
                fut.add_done_callback(ended.put)

        def steal() -> Job | None:
            """The newest drive handed to the pool that no process has taken yet (cancelled
            there, to drive here), or None if there is none."""
            for fut in reversed(list(futures)):
                if fut.running() or fut.done():
                    break  # older ones are taken already too
                job = futures.pop(fut)
                if fut.cancel():
                    return job
                futures[fut] = job  # taken meanwhile
                break
            return None

        def recover() -> None:
            """A pool process died, which breaks the pool: wait until all its processes
            have ended (the others are stopped by the pool, and end their drives), then
            judge each drive it held. One placed in output_dir meanwhile is done; one not
            started goes back to the list; one started is driven again unless its own
            process died under it twice (then it fails, with the cause)."""
            if not broken[0]:
                return
            self._shutdown()  # waits for the processes; every future is settled after it
            while futures:
                settle(ended.get())
            note_started()
            broken[0] = False
            for job in reversed(lost):
                name = str(job.config.name)
                placed = _placed(job)
                pid = runs_on.pop(name, None)
                if placed is not None:  # it ended and was placed; the pool broke after
                    record(job, placed)
                    continue
                if pid is None:  # not started: back to the list, uncharged
                    pending.appendleft(job)
                    continue
                process = self._processes.get(pid)
                cause = _exit_cause(process)
                # the pool stops its other processes (SIGTERM: they end their drives and
                # exit): their drives are driven again, uncharged; the drive whose own
                # process died is charged
                if getattr(process, "exitcode", None) not in (0, -signal.SIGTERM):
                    deaths[name] = deaths.get(name, 0) + 1
                if deaths.get(name, 0) < 2:
                    pending.appendleft(job)  # driven again, once
                    continue
                record(job, Outcome("error", 1, f"the worker process (pid {pid}) died during "
                                    f"the drive ({cause}), twice: not driven again"))
            lost.clear()

        try:
            with _stop_signals():
                try:
                    if not self.drive_here or len(jobs) > 1:
                        if self.method == "fork":  # once here, inherited by every worker
                            warm_up_for(jobs)
                        if self.drive_here and self.min_pool_s > 0 and len(jobs) > 1:
                            # the cheapest drive first, here: the soonest to say whether
                            # the rest are worth a pool (its time, scaled by their costs)
                            job = min(pending, key=drive_cost)
                            pending.remove(job)
                            running_here.append(job)
                            status()
                            took = time.monotonic()
                            outcome = run_job(job)
                            took = time.monotonic() - took
                            running_here.clear()
                            if outcome.interrupted:
                                interruption = Interruption(outcome.exit_code,
                                                            outcome.message)
                                pending.clear()
                            else:
                                with deferred_interrupts():
                                    record(job, outcome)
                            # the rest, scaled by their expected cost beside this one's
                            left_s = took * sum(map(drive_cost, pending)) / max(
                                drive_cost(job), 1e-9)
                            if pending and left_s < self.min_pool_s:
                                if self.on_note is not None:
                                    self.on_note(
                                        f"the first drive took {took:.2f} s: the other "
                                        f"{len(pending)} (~{left_s:.2f} s) are driven in "
                                        "this process, one after the other (a pool of "
                                        f"{self.workers} pays from ~{self.min_pool_s:g} s "
                                        "of drives)")
                                rest = list(pending)
                                pending.clear()

                                def here_status(st: Status) -> None:
                                    if on_status is not None:
                                        on_status(Status(len(jobs), counts["done"],
                                                         counts["failed"], st.running,
                                                         time.monotonic() - t0))

                                interruption = InProcessExecutor().run(rest, record,
                                                                       here_status)
                        if pending:
                            self.start(len(pending) - (1 if self.drive_here else 0))
                    shown = 0.0
                    while pending or futures:
                        if not broken[0]:
                            top_up()
                        note_started()
                        while True:
                            try:
                                fut = ended.get_nowait()
                            except queue.Empty:
                                break
                            with deferred_interrupts():
                                settle(fut)
                        recover()
                        job_here = None
                        if self.drive_here and not broken[0]:
                            with deferred_interrupts():  # taken from the pool: not lost
                                job_here = steal()
                        if job_here is not None:
                            job = job_here
                            running_here.append(job)
                            status()
                            outcome = run_job(job)
                            running_here.clear()
                            if outcome.interrupted:
                                interruption = Interruption(outcome.exit_code,
                                                            outcome.message)
                                break
                            with deferred_interrupts():
                                record(job, outcome)
                        elif futures:
                            with suppress(queue.Empty):
                                fut = ended.get(timeout=0.5)
                                with deferred_interrupts():
                                    settle(fut)
                            recover()
                        if time.monotonic() - shown > 0.2 or not (pending or futures):
                            status()
                            shown = time.monotonic()
                except KeyboardInterrupt:
                    interruption = Interruption(130, "interrupted by the user (Ctrl-C)")
                except _StopSignal as exc:
                    interruption = Interruption(exc.exit_code, exc.message)
            if interruption is not None:
                with deferred_interrupts():  # a second Ctrl-C must not lose finished drives
                    if self._stopped is not None:
                        self._stopped.set()  # a job a worker has taken, not started, stays
                    self._stop(futures, settle)
            status()
        finally:
            self.close()
        return interruption

    def close(self) -> None:
        """Stop the pool's processes (after :meth:`run`, or a :meth:`start` not followed by
        one); a later :meth:`start` starts new ones."""
        self._shutdown()
        if self._started is not None:
            self._started.close()
            self._started.join_thread()
            self._started = None
            self._ctx = None
        if self._frozen:  # what start() froze is the collector's again
            gc.unfreeze()
            self._frozen = False

    def _stop(self, futures: dict[Future[Outcome], Job],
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
