"""The real ROS graph for the tests: a ``roscore`` on a port of its own, ``ssmr sim`` on it,
``rostopic echo`` as an independent subscriber, ``rosbag record``, ``ssmr drive`` in a child
process. Every process is started here and stopped by its PID (a roscore by its process
group: roslaunch starts rosmaster and rosout as its children); every wait is bounded.

Without ROS (no roscore/rostopic/rosbag on PATH, or rospy not importable) the tests skip
with the reason, unless ``SSMR_REQUIRE_ROS=1`` (set by .ci/run): then they fail.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml

from ssmr_cli.links.ros.ros1 import master_pid

REQUIRE_ROS = os.environ.get("SSMR_REQUIRE_ROS") == "1"
_REASON: list[str | None] = []


def ros_missing() -> str | None:
    """Why the ROS tests cannot run here (None: they can). Checked once per session, in a
    child process (the test process's own sys.path stays as it is)."""
    if not _REASON:
        tools = [t for t in ("roscore", "rostopic", "rosbag") if shutil.which(t) is None]
        if tools:
            _REASON.append(f"ROS 1 is not installed ({', '.join(tools)} not on PATH; Debian: "
                           "apt-get install ros-core python3-rospy ...)")
        else:
            probe = subprocess.run(
                [sys.executable, "-c", "from ssmr_cli.links.ros.ros1 import load_rospy; "
                 "load_rospy()"], capture_output=True, text=True, timeout=60)
            _REASON.append(None if probe.returncode == 0 else
                           f"rospy does not import: {probe.stderr.strip().splitlines()[-1]}")
    return _REASON[0]


def require_ros() -> None:
    """Skip (or, with SSMR_REQUIRE_ROS=1, fail) when ROS is absent."""
    reason = ros_missing()
    if reason is None:
        return
    if REQUIRE_ROS:
        pytest.fail(f"SSMR_REQUIRE_ROS=1 but {reason}")
    pytest.skip(reason)


#: a drive process's start (imports, the compiled parts from numba's cache, the node, the
#: first odometry) on a loaded 2-core machine, s
START_S = 180.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(cond: Any, timeout_s: float, what: str, poll_s: float = 0.1) -> None:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(poll_s)


def ros_env(master_uri: str, home: Path) -> dict[str, str]:
    return {**os.environ, "ROS_MASTER_URI": master_uri, "ROS_HOSTNAME": "127.0.0.1",
            "ROS_HOME": str(home), "PYTHONUNBUFFERED": "1"}


def _children(pid: int) -> list[int]:
    """The PIDs whose parent is ``pid`` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with contextlib.suppress(OSError, ValueError, IndexError):
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[1]) == pid:
                out.append(int(stat.parent.name))
    return out


class RosCore:
    """``roscore -p PORT`` (never 11311) in its own process group."""

    def __init__(self, tmp: Path, ready_s: float = 60.0) -> None:
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.home = tmp / "ros-home"
        self.home.mkdir(parents=True, exist_ok=True)
        self.env = ros_env(self.uri, self.home)
        self.log = (tmp / f"roscore-{self.port}.log").open("w")
        self.proc = subprocess.Popen(["roscore", "-p", str(self.port)], env=self.env,
                                     stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)

        def up() -> bool:
            if self.proc.poll() is not None:
                raise AssertionError(f"roscore exited with {self.proc.returncode}")
            try:
                master_pid(self.uri, 1.0)
            except OSError:
                return False
            return True

        wait_until(up, ready_s, f"roscore on {self.port}")
        # roslaunch starts rosmaster and rosout in sessions of their own: their PIDs
        self.master_pid = master_pid(self.uri, 5.0)
        wait_until(lambda: len(_children(self.proc.pid)) >= 2, 30.0, "rosout")
        self.pids = [self.proc.pid, *_children(self.proc.pid)]

    def kill(self) -> None:
        """SIGKILL roscore, rosmaster and rosout, by their PIDs."""
        for pid in self.pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        self.proc.wait(timeout=30)

        def gone() -> bool:
            try:
                master_pid(self.uri, 0.5)
            except OSError:
                return True
            return False

        wait_until(gone, 10.0, "the master to stop answering")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)  # roslaunch stops its children
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=20)
        for pid in self.pids:  # whatever is left
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        self.proc.wait(timeout=10)
        self.log.close()


class Child:
    """A child process with its output in a file; stopped by its PID."""

    def __init__(self, args: list[str], env: dict[str, str], out: Path,
                 cwd: Path | None = None) -> None:
        self.out = out
        self._fh = out.open("w")
        self.proc = subprocess.Popen(args, env=env, stdout=self._fh, stderr=subprocess.STDOUT,
                                     cwd=cwd, start_new_session=True)

    def text(self) -> str:
        if not self._fh.closed:
            self._fh.flush()
        return self.out.read_text(encoding="utf-8", errors="replace")

    def send(self, sig: int) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, sig)

    def wait(self, timeout_s: float) -> int:
        return self.proc.wait(timeout=timeout_s)

    def stop(self, sig: int = signal.SIGINT, timeout_s: float = 20.0) -> int:
        if self.proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)
            try:
                self.proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        self._fh.close()
        return int(self.proc.returncode)


def stop_recorder(rec: Child, bag: Path, timeout_s: float = 60.0) -> None:
    """Stop ``rosbag record`` with Ctrl-C and wait until the bag is closed. ``rosbag record``
    is a script whose recorder child writes the index and renames ``BAG.active`` to ``BAG``
    after the script itself has exited, later the busier the machine is."""
    rec.stop(signal.SIGINT, timeout_s)
    active = bag.with_name(bag.name + ".active")
    wait_until(lambda: bag.is_file() and not active.exists(), timeout_s,
               f"rosbag closing {bag.name} ({rec.text()[-300:]!r})")


def ssmr(*args: str) -> list[str]:
    return [sys.executable, "-m", "ssmr_cli.cli.main", *args]


class RosSim(Child):
    """``ssmr sim`` on ROS; ``url`` is the ros:// URL it printed."""

    def __init__(self, core: RosCore, tmp: Path, *, seed: int = 0, terrain: str = "grass",
                 ready_s: float = 120.0, clock: str = "realtime", **ros: Any) -> None:
        cfg = {"terrain": terrain, "seed": seed, "model": "physics", "clock": clock,
               "ros": {"master": f"127.0.0.1:{core.port}", **ros}}
        tag = f"{core.port}{str(ros.get('namespace', '')).replace('/', '-')}-{clock}"
        path = tmp / f"sim-{tag}.yaml"
        path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
        super().__init__(ssmr("sim", str(path)), core.env, tmp / f"sim-{tag}.out")
        self.url = ""

        def ready() -> bool:
            if self.proc.poll() is not None:
                raise AssertionError(f"ssmr sim exited {self.proc.returncode}: {self.text()}")
            for line in self.text().splitlines():
                if line.startswith("robot ros "):
                    self.url = line.split()[2]
            return "\nready" in "\n" + self.text()

        wait_until(ready, ready_s, "ssmr sim on ROS")


class Echo(Child):
    """``rostopic echo -p TOPIC`` (CSV): an independent subscriber."""

    def __init__(self, core: RosCore, topic: str, tmp: Path) -> None:
        name = topic.strip("/").replace("/", "_")
        super().__init__(["rostopic", "echo", "-p", topic], core.env, tmp / f"echo-{name}.csv")

    def twists(self) -> list[tuple[float, float]]:
        """(linear.x, angular.z) of every message received so far."""
        rows = [r.split(",") for r in self.text().splitlines()
                if r and r[0].isdigit()]
        return [(float(r[1]), float(r[6])) for r in rows if len(r) >= 7]


@contextlib.contextmanager
def running_graph(tmp: Path, **sim: Any) -> Iterator[tuple[RosCore, RosSim]]:
    """A roscore and ``ssmr sim`` on ROS (``sim``: RosSim's options) in ``tmp``, both stopped
    afterwards (the core also when the simulator fails to start)."""
    require_ros()
    core = RosCore(tmp)
    try:
        server = RosSim(core, tmp, **sim)
    except BaseException:
        core.stop()
        raise
    try:
        yield core, server
    finally:
        server.stop()
        core.stop()


def drive_config(tmp: Path, url: str, name: str, duration_s: float, **extra: Any) -> Path:
    """A circular drive config over ``url`` (fusion pose) in ``tmp/runs``."""
    robot = {"url": url, "pose_source": "fusion", "terrain": "grass",
             **extra.pop("robot", {})}
    cfg = {"name": name, "manoeuvre": {"kind": "circular", "duration_s": duration_s,
                                       "v0_mps": 0.2, "w0_radps": 0.2},
           "controller": {"kind": "smc"}, "robot": robot,
           "output_dir": str(tmp / "runs"), "seed": 0, **extra}
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg), encoding="utf-8")
    return path


def run_yaml(tmp: Path, name: str) -> dict[str, Any]:
    return yaml.safe_load((tmp / "runs" / name / "run.yaml").read_text(encoding="utf-8"))


def log_rows(tmp: Path, name: str) -> int:
    log = tmp / "runs" / name / "log.csv"
    if not log.exists():
        return 0
    return max(0, len(log.read_text(encoding="utf-8").splitlines()) - 1)
