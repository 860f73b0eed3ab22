"""The executors give the same run folders as one drive after the other: a local process
pool, and a Dask LocalCluster with two worker processes on the loopback (one of them killed
during a drive in one test)."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from ssmr_cli.analysis.evaluation import EvaluationSettings, evaluate_folders
from ssmr_cli.campaign import executors
from ssmr_cli.campaign.executors import (
    ATTEMPTS,
    INCOMING,
    DaskExecutor,
    InProcessExecutor,
    PoolExecutor,
    default_workers,
    worker_cap,
)
from ssmr_cli.campaign.grid import plan_campaign
from ssmr_cli.campaign.runner import CampaignResult, run_campaign
from ssmr_cli.config.campaign import CampaignConfig, ClusterConfig
from ssmr_cli.config.loader import load_config
from ssmr_cli.drive.loop import drive
from ssmr_cli.errors import ConfigError, LinkError

from .conftest import campaign_yaml, comparable, run_folders


def _run(folder: Path, executor: object = None, **over: object) -> CampaignResult:
    folder.mkdir()
    cfg = load_config(campaign_yaml(folder, **over), CampaignConfig)  # type: ignore[arg-type]
    result = run_campaign(cfg, folder, executor)  # type: ignore[arg-type]
    assert not result.failed and not result.interrupted
    return result


def _same_runs(a: Path, b: Path) -> None:
    """Every run folder byte for byte the same apart from time stamps and output_dir."""
    ra, rb = run_folders(a / "out"), run_folders(b / "out")
    assert [p.name for p in ra] == [p.name for p in rb] and ra
    for x, y in zip(ra, rb, strict=True):
        assert comparable(x) == comparable(y), x.name
    assert (a / "out" / "campaign.csv").read_bytes() == (b / "out" / "campaign.csv").read_bytes()
    assert not (b / "out" / INCOMING).exists()


@pytest.fixture(scope="module")
def alone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The small grid driven one after the other in this process (--workers 1)."""
    folder = tmp_path_factory.mktemp("grid") / "alone"
    _run(folder)
    return folder


def test_a_campaigns_run_is_the_same_as_its_drive_alone(alone: Path, tmp_path: Path) -> None:
    cfg = load_config(alone / "c.yaml", CampaignConfig)
    for job in plan_campaign(cfg, alone):
        res = drive(job.config.model_copy(update={"output_dir": str(tmp_path)}))
        assert res.path.name == job.config.name
        assert comparable(res.path) == comparable(alone / "out" / job.config.name)


def test_two_local_workers_give_the_same_runs_and_metrics(alone: Path, tmp_path: Path) -> None:
    _run(tmp_path / "pool", PoolExecutor(2))
    _same_runs(alone, tmp_path / "pool")
    settings = EvaluationSettings()
    metrics = [evaluate_folders(run_folders(f / "out"), settings).per_run
               for f in (alone, tmp_path / "pool")]
    assert metrics[0].equals(metrics[1])


def test_a_missing_cluster_extra_is_a_one_line_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    tmp_path.joinpath("c").mkdir()
    cfg = load_config(campaign_yaml(tmp_path / "c"), CampaignConfig)
    with pytest.raises(ConfigError) as err:
        run_campaign(cfg, tmp_path / "c", DaskExecutor(ClusterConfig(address="tcp://x:1")))
    assert str(err.value) == ("cluster: Dask is not installed; install the extra with "
                              "pip install 'ssmr[cluster]' (dask and distributed)")


@pytest.fixture(scope="module")
def cluster() -> object:
    """A Dask LocalCluster: two single-threaded worker processes, loopback only."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  worker_dashboard_address=None) as lc:
        yield lc


@pytest.mark.parametrize("files", ["send", "shared"])
def test_a_dask_cluster_gives_the_same_runs(
    alone: Path, tmp_path: Path, cluster: object, files: str
) -> None:
    spec = ClusterConfig(address=cluster.scheduler_address, files=files)  # type: ignore[attr-defined]
    _run(tmp_path / "dask", DaskExecutor(spec))
    _same_runs(alone, tmp_path / "dask")


def test_a_worker_killed_during_a_drive_leaves_a_complete_campaign(
    tmp_path: Path, cluster: object
) -> None:
    distributed = pytest.importorskip("distributed")
    address = cluster.scheduler_address  # type: ignore[attr-defined]
    # drives at the robot's pace (2 s each), so that one is surely running when killed
    over = {"drive": {"realtime": True}, "duration_s": 2}
    (tmp_path / "alone").mkdir()
    alone = load_config(campaign_yaml(tmp_path / "alone", **over), CampaignConfig)
    run_campaign(alone, tmp_path / "alone")
    killed: list[str] = []

    def kill_a_busy_worker() -> None:
        with distributed.Client(address, set_as_default=False) as client:
            pids = client.run(os.getpid)
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                busy = [w for w, keys in client.processing().items() if keys]
                if busy:
                    time.sleep(0.7)  # well inside the drive
                    killed.extend(client.processing()[busy[0]])
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    return
                time.sleep(0.05)

    killer = threading.Thread(target=kill_a_busy_worker)
    killer.start()
    result = _run(tmp_path / "dask", DaskExecutor(ClusterConfig(address=address)), **over)
    killer.join()
    assert killed, "no worker was killed"
    assert len(result.runs) == 4  # every drive, the killed one run again elsewhere
    _same_runs(tmp_path / "alone", tmp_path / "dask")
    for run in run_folders(tmp_path / "dask" / "out"):  # no partial folder
        assert (run / "run.yaml").read_text().count("ended: completed") == 1


def test_an_unreachable_scheduler_is_a_link_error_naming_it(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    tmp_path.joinpath("c").mkdir()
    cfg = load_config(campaign_yaml(tmp_path / "c"), CampaignConfig)
    spec = ClusterConfig(address="tcp://127.0.0.1:9", connect_timeout_s=1)
    with pytest.raises(LinkError, match=r"^cluster\.address: cannot connect to the Dask "
                       r"scheduler at tcp://127\.0\.0\.1:9: "):
        run_campaign(cfg, tmp_path / "c", DaskExecutor(spec))
    assert not [p for p in (tmp_path / "c" / "out").iterdir() if not p.name.startswith(".")]
    # nothing but the lock file


def _kill_worker_of(pool: PoolExecutor, tmp: Path, times: int, name: str | None = None,
                    timeout_s: float = 120) -> list[str]:
    """Kill -9 the pool process running a drive (``name``, or the first seen) ``times``
    times, each well inside the drive; returns the names of the drives killed."""
    killed: list[str] = []
    deadline = time.monotonic() + timeout_s
    while len(killed) < times and time.monotonic() < deadline:
        for job, pid in list(pool.running.items()):
            if (name or (killed[0] if killed else None)) not in (None, job):
                continue
            time.sleep(0.7)  # inside the drive (2 s at the robot's pace)
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
                killed.append(job)
            while pool.running.get(job) == pid and time.monotonic() < deadline:
                time.sleep(0.02)  # until the campaign has seen it
            break
        time.sleep(0.02)
    return killed


def test_a_pool_worker_killed_during_a_drive_costs_only_that_drive_which_is_driven_again(
        tmp_path: Path) -> None:
    over = {"drive": {"realtime": True}, "duration_s": 2}
    (tmp_path / "alone").mkdir()
    run_campaign(load_config(campaign_yaml(tmp_path / "alone", **over), CampaignConfig),
                 tmp_path / "alone")
    pool = PoolExecutor(2, drive_here=False)
    killed: list[str] = []
    killer = threading.Thread(target=lambda: killed.extend(_kill_worker_of(pool, tmp_path, 1)))
    killer.start()
    result = _run(tmp_path / "pool", pool, **over)
    killer.join()
    assert len(killed) == 1, "no worker was killed"
    assert len(result.runs) == 4 and not result.failed  # all four, the killed one again
    _same_runs(tmp_path / "alone", tmp_path / "pool")
    # the killed drive's half-written folder is set aside, not a run (so is the drive the
    # pool stopped beside it, which was driven again too)
    aside = [p.name for p in (tmp_path / "pool" / "out" / ATTEMPTS).iterdir()]
    assert any(a.startswith(f"{killed[0]}-partial-") for a in aside), aside
    assert len(aside) <= 2


def test_a_drive_whose_worker_dies_twice_fails_with_the_cause_and_the_rest_complete(
        tmp_path: Path) -> None:
    over = {"drive": {"realtime": True}, "duration_s": 2}
    (tmp_path / "c").mkdir()
    cfg = load_config(campaign_yaml(tmp_path / "c", **over), CampaignConfig)
    pool = PoolExecutor(2, drive_here=False)
    killed: list[str] = []
    killer = threading.Thread(target=lambda: killed.extend(_kill_worker_of(pool, tmp_path, 2)))
    killer.start()
    result = run_campaign(cfg, tmp_path / "c", pool)
    killer.join()
    assert len(killed) == 2 and killed[0] == killed[1]
    assert len(result.runs) == 4 and not result.interrupted
    ((job, outcome),) = result.failed
    assert job.config.name == killed[0] and outcome.run is None
    assert re.fullmatch(r"the worker process \(pid \d+\) died during the drive \(killed by "
                        r"SIGKILL\), twice: not driven again", outcome.message), outcome.message
    table = pd.read_csv(tmp_path / "c" / "out" / "campaign.csv")
    assert (table.ended == "completed").sum() == 3
    assert len(run_folders(tmp_path / "c" / "out")) == 3


def test_workers_beyond_what_the_machine_runs_are_capped_and_said(
        monkeypatch: pytest.MonkeyPatch) -> None:
    n, said = worker_cap(10_000)
    assert n == min(default_workers(), n) and n <= default_workers()
    assert said is not None and said.startswith("--workers 10000: this machine runs at most "
                                                f"{n} at once")
    assert worker_cap(1) == (1, None)
    monkeypatch.setattr(executors, "_available_bytes", lambda: 2 * executors.WORKER_BYTES)
    monkeypatch.setattr(executors, "default_workers", lambda: 64)
    n, said = worker_cap(80)
    assert n == 2 and said is not None and "(64 core(s), " in said and "GB of memory" in said


def _what_this_worker_has() -> tuple[list[str], int]:
    """In a pool worker, before any drive: the checkpoints this process has parsed and
    torch's thread count."""
    import torch

    from ssmr_cli.estimation import online

    return [key[0] for key in online._LOADED], torch.get_num_threads()


@pytest.mark.skipif(executors.start_method() != "fork", reason="the pool forks on Linux only")
def test_forked_workers_start_with_the_checkpoint_the_campaign_loaded(tmp_path: Path) -> None:
    from ssmr_cli.estimation.online import SHIPPED_CHECKPOINTS

    ckpt = tmp_path / "mine.pt"  # a file no other test has loaded in this process
    ckpt.write_bytes((SHIPPED_CHECKPOINTS / "pioneer-3at.pt").read_bytes())
    cfg = load_config(campaign_yaml(tmp_path, estimator="learned", checkpoint="mine.pt"),
                      CampaignConfig)
    executors.warm_up_for(plan_campaign(cfg, tmp_path))
    pool = PoolExecutor(2, drive_here=False)
    pool.start(1)
    try:
        assert pool._pool is not None
        loaded, threads = pool._pool.submit(_what_this_worker_has).result(timeout=120)
    finally:
        pool.close()
    assert str(ckpt.resolve()) in loaded  # parsed here, not in the worker
    assert threads == 1


def test_an_unreadable_checkpoint_is_each_learned_drives_error_on_a_pool(tmp_path: Path) -> None:
    (tmp_path / "bad.pt").write_bytes(b"not a torch checkpoint")
    cfg = load_config(campaign_yaml(tmp_path, estimator="learned", checkpoint="bad.pt"),
                      CampaignConfig)
    result = run_campaign(cfg, tmp_path, PoolExecutor(2))
    assert not result.interrupted and len(result.runs) == 4
    failed = {job.config.controller.kind: outcome for job, outcome in result.failed}
    assert len(result.failed) == 2 and set(failed) == {"smc-ss"}  # the SMC drives completed
    for outcome in failed.values():
        assert re.search(r"controller\.estimator\.checkpoint: .*bad\.pt: not a readable torch "
                         r"checkpoint", outcome.message), outcome.message


def test_the_pool_takes_drives_from_the_front_and_this_process_from_the_back(
        alone: Path, tmp_path: Path) -> None:
    pool = PoolExecutor(2)
    result = _run(tmp_path / "pool", pool)
    names = [job.config.name for job, _ in result.runs]
    planned = [job.config.name for job in plan_campaign(
        load_config(tmp_path / "pool" / "c.yaml", CampaignConfig), tmp_path / "pool")]
    assert names == planned  # the result in the grid's order, whoever drove what
    order = [job.config.name for job in executors.balanced(plan_campaign(
        load_config(tmp_path / "pool" / "c.yaml", CampaignConfig), tmp_path / "pool"))]
    assert sorted(order) == sorted(planned)
    assert order[0] in pool.running  # a pool process's first drive: the costliest
    assert order[-1] not in pool.running  # this process's, taken back from the pool
    _same_runs(alone, tmp_path / "pool")


def test_a_pool_shares_the_costliest_drives_first_from_both_ends(tmp_path: Path) -> None:
    """The pool's processes take from the front, this one from the back: the order puts the
    costliest drives at both ends and the cheapest in the middle, where the two meet."""
    cfg = load_config(campaign_yaml(tmp_path, estimator="learned", seeds=[0, 1, 2]),
                      CampaignConfig)
    jobs = plan_campaign(cfg, tmp_path)
    by_kind = {job.config.controller.kind: executors.drive_cost(job) for job in jobs}
    assert by_kind["smc-ss"] == executors.LEARNED_COST * by_kind["smc"]
    order = executors.balanced(jobs)
    assert sorted(j.config.name for j in order) == sorted(str(j.config.name) for j in jobs)
    costs = [executors.drive_cost(job) for job in order]
    front, back = costs[: (len(costs) + 1) // 2], costs[(len(costs) + 1) // 2:][::-1]
    assert front == sorted(front, reverse=True) and back == sorted(back, reverse=True)
    assert costs[0] == costs[-1] == max(costs) and min(costs) in costs[2:-2]


def test_drives_too_short_for_a_pool_are_driven_here_and_that_is_said_once(
        tmp_path: Path) -> None:
    """The first drive (here) shows that the rest take less than min_pool_s: no pool is
    started, the rest are driven here, the user is told once; the run folders are those of
    one worker."""
    _run(tmp_path / "one", InProcessExecutor(), seeds=[0, 1, 2])
    pool = PoolExecutor(2, min_pool_s=1000.0)
    notes: list[str] = []
    pool.on_note = notes.append
    result = _run(tmp_path / "two", pool, seeds=[0, 1, 2])
    assert not result.interrupted and len(result.runs) == 6 and not result.failed
    assert pool.running == {} and pool._processes == {}  # no pool process started
    assert len(notes) == 1 and re.fullmatch(
        r"the first drive took \d+\.\d\d s: the other 5 \(~\d+\.\d\d s\) are driven in this "
        r"process, one after the other \(a pool of 2 pays from ~1000 s of drives\)", notes[0])
    _same_runs(tmp_path / "one", tmp_path / "two")


def test_drives_worth_a_pool_get_one_after_the_first(tmp_path: Path) -> None:
    pool = PoolExecutor(2, min_pool_s=1e-6)
    notes: list[str] = []
    pool.on_note = notes.append
    result = _run(tmp_path / "c", pool, seeds=[0, 1, 2, 3])
    assert not result.interrupted and len(result.runs) == 8 and not result.failed
    assert notes == [] and pool.running  # the pool's process drove some of them
    assert len(set(pool.running.values())) == 1 and os.getpid() not in pool.running.values()


def test_a_pool_shuts_down_after_a_ctrl_c_caught_its_manager_thread_starting() -> None:
    """A Ctrl-C that ends ``Thread.start()``'s wait for the pool's new manager thread leaves
    a thread that starts a moment later; ``shutdown`` before that raised "cannot join thread
    before it is started" and the campaign ended in a traceback instead of exit 130."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(1, mp_context=mp.get_context("fork"))
    assert pool.submit(int, "3").result(timeout=60) == 3
    real = pool._executor_manager_thread  # type: ignore[attr-defined]
    procs = list(pool._processes.values())  # type: ignore[attr-defined]
    assert real is not None and procs
    late = threading.Thread(target=real.join)  # stands in for it, started 0.2 s late
    pool._executor_manager_thread = late  # type: ignore[attr-defined]
    starter = threading.Timer(0.2, late.start)
    starter.start()
    t0 = time.monotonic()
    executors.shutdown_pool(pool)
    starter.join()
    assert time.monotonic() - t0 >= 0.19  # it waited for the late start
    assert not real.is_alive() and not late.is_alive()
    assert not any(p.is_alive() for p in procs)


#: a campaign on a pool whose every new process is sent Ctrl-C the instant it is forked
_CTRL_C_AT_FORK = """
import os, signal, sys
from pathlib import Path
from ssmr_cli.campaign.executors import PoolExecutor
from ssmr_cli.campaign.runner import run_campaign
from ssmr_cli.config.campaign import CampaignConfig
from ssmr_cli.config.loader import load_config
from tests.campaign.conftest import campaign_yaml

main = os.getpid()
os.register_at_fork(after_in_child=lambda: os.kill(os.getpid(), signal.SIGINT))
folder = Path(sys.argv[1])
folder.mkdir()
cfg = load_config(campaign_yaml(folder, seeds=[0, 1, 2, 3]), CampaignConfig)
pool = PoolExecutor(2, min_pool_s=1e-6)
result = run_campaign(cfg, folder, pool)
assert os.getpid() == main, "a forked process ran on in the campaign's code"
print(len(result.runs), len(result.failed), result.interrupted,
      len(set(pool.running.values())), flush=True)
"""


def test_a_ctrl_c_in_the_instant_a_pool_process_is_forked_is_ignored_by_it(
        tmp_path: Path) -> None:
    """A pool process starts as a copy of the campaign, with its handlers: Ctrl-C before its
    initializer ran ended it in multiprocessing's start-up (its own KeyboardInterrupt
    traceback; the pool broke). The signals are blocked while the pool forks and unblocked
    once the process ignores Ctrl-C: the campaign completes, and no process says a word."""
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(root), *filter(None, [os.environ.get("PYTHONPATH")])])}
    done = subprocess.run([sys.executable, "-c", _CTRL_C_AT_FORK, str(tmp_path / "c")],
                          capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["8", "0", "False", "1"]  # one pool process drove some
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr, \
        done.stderr
