"""Benchmark (not a test): ``ssmr campaign`` wall time with 1 and N local workers.

    python benchmarks/bench_campaign.py [--workers 2]
                                        [--part grid|training|sweep|cpu|timeline|startup|all]
                                        [--repeats 3] [--autogroup-nice -15]

``grid``: the paper's grid at two sizes, each with ``--workers 1`` and ``--workers N``: 120
drives (SMC and SMC-SS with the learned estimator, the shipped checkpoint; straight, circular
and bow at their full durations; 20 seeds on grass) and 36 short drives (the same two
controllers and three manoeuvres, 6 seeds, 5 s of each manoeuvre): the speed-up, which the
pool must reach at the large size (>= 1.8x on two cores) and never lose at the small one.

``training``: the 96-drive ``configs/campaign/training-grass.yaml`` with ``--workers 1`` and
``--workers N`` (each into a fresh temporary folder), the speed-up, and whether the two give
the same run folders (log.csv byte for byte, run.yaml apart from time stamps).
``sweep``: a 1,000-drive sweep of short straight drives (5 s of simulated time, SMC on grass,
10 seeds x 100 values of controller.gains.gamma1) with 1 and N workers: drives per second in
all and per worker.
``cpu``: the CPU time of one such drive (200 of them) in this process and in a pool worker,
which the machine's load does not change: what a worker costs beyond the drive itself.
``timeline``: the 120-drive grid with 1 and N workers, every process traced
(``benchmarks/campaign_trace/sitecustomize.py``): each process's CPU seconds (user + system,
which the load changes little), how much of it came before its first drive, and when its
warm-up, planning, torch import and drives ran: the campaign's critical path.
``startup``: the CPU seconds (user + system, fewest of 3 fresh interpreters) of the imports
a campaign's process needs before its first drive, and of those it no longer imports (torch,
pandas, scipy), each in a fresh interpreter.
Each campaign is run as a user runs it (``ssmr campaign`` in a subprocess), start-up
included. The load average is printed before each timing: with other work on the machine
the processes get whatever share the scheduler gives them, so wall times and speed-ups mean
something only on an otherwise idle machine (the ``cpu`` part does not depend on it). On a
shared Linux machine with autogroup scheduling (``/proc/sys/kernel/sched_autogroup_enabled``)
every session gets an equal share of the CPU whatever its number of processes, so N workers
cannot be faster than one while other sessions are busy; ``--autogroup-nice -15`` (root) puts
the benchmark in a session of its own with that weight, which approximates an idle machine.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import yaml
from machine import machine_line

from ssmr_cli.campaign.executors import init_worker, run_job, start_method, warm_up_for
from ssmr_cli.campaign.grid import plan_campaign
from ssmr_cli.config.campaign import CampaignConfig
from ssmr_cli.config.loader import load_config

REPO = Path(__file__).resolve().parents[1]


def timed_campaign(config: Path, out: Path, workers: int,
                   env: dict[str, str] | None = None) -> float:
    print(f"  load average {os.getloadavg()[0]:.2f}; --workers {workers} ...", flush=True)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ssmr_cli.cli.main", "campaign", str(config),
                    "--output", str(out), "--workers", str(workers)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return time.perf_counter() - t0


def same_runs(a: Path, b: Path) -> bool:
    names = sorted(p.name for p in a.iterdir() if p.is_dir() and not p.name.startswith("."))
    other = sorted(p.name for p in b.iterdir() if p.is_dir() and not p.name.startswith("."))
    if names != other:
        return False
    for name in names:
        if (a / name / "log.csv").read_bytes() != (b / name / "log.csv").read_bytes():
            return False
        ma, mb = (yaml.safe_load((f / name / "run.yaml").read_text()) for f in (a, b))
        for m in (ma, mb):
            for k in ("start_time", "end_time"):
                m.pop(k)
            m["config"].pop("output_dir")
        if ma != mb:
            return False
    return True


def training(workers: int, tmp: Path, repeats: int = 1) -> None:
    config = REPO / "configs" / "campaign" / "training-grass.yaml"
    one = many = math.inf
    for i in range(repeats):  # alternating, the fastest of each: the least disturbed
        suffix = f"-{i}" if i else ""
        one = min(one, timed_campaign(config, tmp / f"w1{suffix}", 1))
        many = min(many, timed_campaign(config, tmp / f"w{workers}{suffix}", workers))
    n = sum(1 for p in (tmp / "w1").iterdir() if p.is_dir() and not p.name.startswith("."))
    print(f"training-grass.yaml ({n} drives, fastest of {repeats}): --workers 1 {one:.1f} s, "
          f"--workers {workers} "
          f"{many:.1f} s, speed-up {one / many:.2f}x; same run folders: "
          f"{same_runs(tmp / 'w1', tmp / f'w{workers}')}")


def grid_config(tmp: Path, seeds: int, duration_s: float | None) -> Path:
    """The paper's grid (``configs/campaign/paper-grass.yaml``) with ``seeds`` seeds and, if
    given, every manoeuvre cut to ``duration_s``."""
    drives = {}
    for m in ("straight", "circular", "bow"):
        drive = yaml.safe_load((REPO / "trajectories" / f"{m}.yaml").read_text())
        if duration_s is not None:
            drive["manoeuvre"]["duration_s"] = duration_s
        path = tmp / f"grid-{m}-{duration_s}.yaml"
        path.write_text(yaml.safe_dump(drive, sort_keys=False))
        drives[m] = path.name
    cfg = {
        "drive_configs": drives, "manoeuvres": list(drives), "controllers": ["smc", "smc-ss"],
        "estimator": "learned", "fallback": False, "terrains": ["grass"],
        "seeds": list(range(seeds)), "output_dir": "out",
    }  # fmt: skip
    path = tmp / f"grid-{seeds}-{duration_s}.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def grid(workers: int, tmp: Path, repeats: int = 1) -> None:
    for seeds, duration_s, what in ((20, None, "full-length"), (6, 5.0, "5 s")):
        config = grid_config(tmp, seeds, duration_s)
        ones: list[float] = []
        manys: list[float] = []
        for i in range(repeats):  # alternating: each pair ran at about the same machine speed
            ones.append(timed_campaign(config, tmp / f"grid{seeds}-w1-{i}", 1))
            manys.append(timed_campaign(config, tmp / f"grid{seeds}-w{workers}-{i}", workers))
        one, many = min(ones), min(manys)
        pairs = [a / b for a, b in zip(ones, manys, strict=True)]
        n = sum(1 for p in (tmp / f"grid{seeds}-w1-0").iterdir()
                if p.is_dir() and not p.name.startswith("."))
        print(f"grid of {n} {what} drives (SMC, SMC-SS learned; 3 manoeuvres, {seeds} seeds; "
              f"fastest of {repeats}): --workers 1 {one:.2f} s, --workers {workers} "
              f"{many:.2f} s, speed-up {one / many:.2f}x; each pair's speed-up "
              f"{', '.join(f'{r:.2f}' for r in pairs)} (median {statistics.median(pairs):.2f}x)"
              f"; same run folders: "
              f"{same_runs(tmp / f'grid{seeds}-w1-0', tmp / f'grid{seeds}-w{workers}-0')}",
              flush=True)


def sweep_config(tmp: Path) -> Path:
    drive = yaml.safe_load((REPO / "trajectories" / "straight.yaml").read_text())
    drive["manoeuvre"]["duration_s"] = 5
    (tmp / "short-straight.yaml").write_text(yaml.safe_dump(drive, sort_keys=False))
    cfg = {
        "drive_configs": {"straight": "short-straight.yaml"}, "manoeuvres": ["straight"],
        "controllers": ["smc"], "terrains": ["grass"], "seeds": list(range(10)),
        "sweep": {"controller.gains.gamma1": [round(0.05 + 0.01 * i, 2) for i in range(100)]},
        "output_dir": "out",
    }  # fmt: skip
    path = tmp / "sweep-1000.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def sweep(workers: int, tmp: Path) -> None:
    config = sweep_config(tmp)
    for w in (1, workers):
        wall = timed_campaign(config, tmp / f"sweep-w{w}", w)
        n = sum(1 for p in (tmp / f"sweep-w{w}").iterdir()
                if p.is_dir() and not p.name.startswith("."))
        print(f"sweep of {n} short straight drives (5 s each), --workers {w}: {wall:.1f} s, "
              f"{n / wall:.1f} drives/s, {n / wall / w:.1f} drives/s per worker")


#: the tracer (sitecustomize) the timeline part puts on PYTHONPATH
TRACER = Path(__file__).resolve().parent / "campaign_trace"


def _read_trace(folder: Path) -> dict[int, list[tuple[float, float, str, str]]]:
    procs = {}
    for f in folder.glob("*.tsv"):
        rows = [line.rstrip("\n").split("\t") for line in f.read_text().splitlines()]
        procs[int(f.stem)] = [(float(t), float(c), what, detail) for t, c, what, detail in rows]
    return procs


def _spans(events: list[tuple[float, float, str, str]], name: str) -> list[tuple[float, float,
                                                                                   float]]:
    """(start time, wall s, CPU s) of each call of ``name`` (outermost calls only)."""
    out, open_ = [], {}
    for t, c, what, detail in events:
        if what == f"begin {name}" and detail not in open_:
            open_[detail] = (t, c, 0)
        elif what == f"begin {name}":
            t0, c0, depth = open_[detail]
            open_[detail] = (t0, c0, depth + 1)
        elif what == f"end {name}" and detail in open_:
            t0, c0, depth = open_.pop(detail)
            if depth:
                open_[detail] = (t0, c0, depth - 1)
            else:
                out.append((t0, t - t0, c - c0))
    return out


def timeline(workers: int, tmp: Path) -> None:
    """The 120-drive grid with 1 and ``workers`` workers, each process traced: where its CPU
    time goes (load-independent, unlike the wall times) and when each phase ran."""
    config = grid_config(tmp, 20, None)
    for w in (1, workers):
        trace = tmp / f"trace-w{w}"
        trace.mkdir()
        env = {**os.environ, "SSMR_TRACE_DIR": str(trace),
               "PYTHONPATH": os.pathsep.join(p for p in (str(TRACER),
                                                          os.environ.get("PYTHONPATH")) if p)}
        wall = timed_campaign(config, tmp / f"timeline-w{w}", w, env)
        procs = _read_trace(trace)
        t0 = min(ev[0][0] for ev in procs.values())
        total = 0.0
        print(f"--workers {w}: {wall:.2f} s wall (start-up included); per process, CPU s "
              "(user+system) and when (s from the campaign's start):")
        for pid, ev in sorted(procs.items(), key=lambda kv: kv[1][0][0]):
            cpu_s = max(c for _, c, _, _ in ev)
            total += cpu_s
            forked = next((d for _, _, what, d in ev if what == "forked"), None)
            role = f"forked worker ({forked})" if forked else "campaign"
            if not forked and any(what == "begin import" and d.endswith("worker_preload")
                                  for _, _, what, d in ev):
                role = "forkserver"
            phases = []
            for label, name in (("warm-up", "warm_up_for"), ("planning", "plan_campaign"),
                                ("kernels", "compile_if_uncached")):
                for start, _, c in _spans(ev, name)[:1]:
                    phases.append(f"{label} {c:.2f} at {start - t0:.2f}")
            for t, c, what, d in ev:
                if what == "begin import" and d == "torch":
                    end = next((e for e in ev if e[2] == "end import" and e[3] == "torch"), None)
                    if end is not None:
                        phases.append(f"torch import {end[1] - c:.2f} at {t - t0:.2f}")
            drives = _spans(ev, "run_job")
            before = next((c for t, c, what, _ in ev if what == "begin run_job"), cpu_s)
            if drives:
                phases.append(f"{len(drives)} drives {sum(d[2] for d in drives):.2f} "
                              f"from {drives[0][0] - t0:.2f} to "
                              f"{drives[-1][0] + drives[-1][1] - t0:.2f}")
            print(f"  pid {pid} {role}: {cpu_s:.2f} CPU s, {before:.2f} before its first "
                  f"drive; {'; '.join(phases)}")
        print(f"  all processes: {total:.2f} CPU s", flush=True)


#: what a campaign's process imports before its first drive, step by step (each statement in
#: a fresh interpreter, so each includes the ones above it); then what it no longer imports
STARTUP = (
    ("the interpreter", "pass"),
    ("numba (with numpy)", "import numba"),
    ("+ numpy, pydantic, typer, rich, yaml", "import numba, pydantic, typer, rich.progress, yaml"),
    ("+ the command (ssmr_cli.cli.main)", "import ssmr_cli.cli.main"),
    ("+ the drive path (campaign, simulator, learned estimator)",
     "import ssmr_cli.cli.main, ssmr_cli.campaign.runner, ssmr_cli.campaign.executors, "
     "ssmr_cli.robot.sim_backend, ssmr_cli.estimation.online, ssmr_cli.estimation.fast"),
    ("not imported: torch", "import torch"),
    ("not imported: pandas", "import pandas"),
    ("not imported: scipy.optimize", "import scipy.optimize"),
)


def _child_cpu(statement: str) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", statement], check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def startup(repeats: int = 3) -> None:
    print(f"CPU s (user + system) of a fresh interpreter's imports, fewest of {repeats}; "
          f"load average {os.getloadavg()[0]:.2f}:")
    for label, statement in STARTUP:
        print(f"  {label}: {min(_child_cpu(statement) for _ in range(repeats)):.2f}",
              flush=True)
    print("  (the compiled kernels' cache load and the planning: --part timeline)")


def _timed(job: Any) -> float:
    t = time.process_time()
    run_job(job)
    return time.process_time() - t


def cpu(workers: int, tmp: Path, n: int = 200) -> None:
    config = sweep_config(tmp)
    cfg = load_config(config, CampaignConfig)
    per_drive = {}
    for mode in ("in process", "pool worker"):
        cfg.output_dir = str(tmp / f"cpu-{mode.replace(' ', '-')}")
        Path(cfg.output_dir).mkdir()
        jobs = plan_campaign(cfg, tmp)[:n]
        if mode == "in process":
            times = [_timed(j) for j in jobs]
        else:  # as the campaign's pool starts them: forked once warm (Linux)
            method = start_method()
            ctx = multiprocessing.get_context(method)
            if method == "fork":
                warm_up_for(jobs)
            else:
                ctx.set_forkserver_preload(["ssmr_cli.campaign.executors"])
            with ProcessPoolExecutor(workers, mp_context=ctx, initializer=init_worker,
                                     initargs=(ctx.Event(),)) as pool:
                times = list(pool.map(_timed, jobs))
        per_drive[mode] = 1000 * statistics.median(times)
    print(f"CPU per short straight drive (median of {n}): in process "
          f"{per_drive['in process']:.1f} ms, in a pool worker {per_drive['pool worker']:.1f} ms")


def compile_bytecode() -> None:
    """Compile the package's modules to bytecode (``__pycache__``), as ``pip install`` does
    and as a user's first run leaves them. Without it, where ``PYTHONDONTWRITEBYTECODE`` is
    set (this machine sets it), an editable install compiles every module it imports from
    source in every process (about 0.25 CPU s of each ``ssmr`` command's start-up), which no
    user's second run pays; with it, both worker counts start as a user's campaign does."""
    import compileall

    ok = compileall.compile_dir(str(REPO / "ssmr_cli"), quiet=2)
    flag = os.environ.get("PYTHONDONTWRITEBYTECODE")
    print(f"the package's bytecode compiled ({'ok' if ok else 'with errors'}); "
          f"PYTHONDONTWRITEBYTECODE={flag!r} for the campaigns")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--part", choices=("grid", "training", "sweep", "cpu", "timeline", "startup",
                                       "all"),
                    default="all")
    ap.add_argument("--repeats", type=int, default=1,
                    help="grid, training: runs of each, fastest kept")
    ap.add_argument("--autogroup-nice", type=int, default=None,
                    help="run in a new session whose autogroup has this nice value (Linux)")
    args = ap.parse_args()
    print(machine_line())
    if args.autogroup_nice is not None:
        if os.getpid() != os.getsid(0):
            os.setsid()
        Path("/proc/self/autogroup").write_text(str(args.autogroup_nice))
        print(f"autogroup: {Path('/proc/self/autogroup').read_text().strip()}")
    compile_bytecode()
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as tmp:
        if args.part in ("grid", "all"):
            grid(args.workers, Path(tmp), args.repeats)
        if args.part in ("training", "all"):
            training(args.workers, Path(tmp), args.repeats)
        if args.part in ("sweep", "all"):
            sweep(args.workers, Path(tmp))
        if args.part in ("cpu", "all"):
            cpu(args.workers, Path(tmp))
        if args.part in ("timeline", "all"):
            timeline(args.workers, Path(tmp))
        if args.part in ("startup", "all"):
            startup()


if __name__ == "__main__":
    main()
