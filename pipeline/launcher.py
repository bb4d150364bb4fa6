"""A private ROS master (roscore on a free port, own ROS_HOME) and the processes started
against it, all stopped by ``close`` (process groups, SIGINT then SIGKILL). Used by the
integration tests and the benchmarks; it starts programs, it does not import rospy."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Dict, List, Optional

ROOT = Path(__file__).resolve().parents[1]
DEVEL = ROOT / "devel"  # the generated action messages (scripts/gen_actions.py)
HAVE_ROS = shutil.which("roscore") is not None and shutil.which("roslaunch") is not None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _prepend(path: Path, variable: str) -> str:
    rest = os.environ.get(variable, "")
    return f"{path}:{rest}" if rest else str(path)


class RosMaster:
    """roscore on a free port; ``launch`` starts roslaunch in its own process group."""

    def __init__(self, home: Path) -> None:
        self.port = free_port()
        self.env: Dict[str, str] = dict(os.environ)
        self.env.update(
            ROS_MASTER_URI=f"http://127.0.0.1:{self.port}",
            ROS_HOME=str(home),
            # as scripts/env.sh sets them: this package, then the generated messages
            ROS_PACKAGE_PATH=f"{ROOT}:{DEVEL / 'share'}",
            PYTHONPATH=_prepend(DEVEL / "lib" / "python3" / "dist-packages", "PYTHONPATH"),
            CMAKE_PREFIX_PATH=_prepend(DEVEL, "CMAKE_PREFIX_PATH"),
            ROS_IP="127.0.0.1",
            PATH=f"{Path(sys.executable).parent}:{os.environ.get('PATH', '')}",
            PYTHONUNBUFFERED="1",
        )
        self.env.pop("ROS_HOSTNAME", None)
        self.procs: List[subprocess.Popen[bytes]] = []
        self.core = self.start(["roscore", "-p", str(self.port)], home / "roscore.log")
        self._wait_for_master()

    def start(self, argv: List[str], log: Path) -> subprocess.Popen[bytes]:
        proc = subprocess.Popen(
            argv,
            env=self.env,
            stdout=log.open("w"),
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.procs.append(proc)
        return proc

    def _wait_for_master(self, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ok = (
                subprocess.run(
                    ["rosparam", "get", "/rosdistro"], env=self.env, capture_output=True
                ).returncode
                == 0
            )
            if ok:
                return
            time.sleep(0.2)
        raise RuntimeError("roscore did not come up")

    def run(self, argv: List[str], timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run(argv, env=self.env, capture_output=True, text=True, timeout=timeout_s)

    @staticmethod
    def stop(
        proc: subprocess.Popen[bytes], sig: int = signal.SIGINT, timeout_s: float = 25.0
    ) -> None:
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        except ProcessLookupError:
            pass

    def close(self) -> None:
        for proc in reversed(self.procs):
            self.stop(proc)
        self._kill_strays()

    def _kill_strays(self) -> None:
        """roslaunch runs each node in its own session; a node that outlived its roslaunch
        is found by this master's private log folder on its command line and killed by PID."""
        marker = f"__log:={self.env['ROS_HOME']}"
        for entry in Path("/proc").iterdir():
            if not entry.name.isdigit():
                continue
            try:
                cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if marker in cmdline:
                with contextlib.suppress(ProcessLookupError):
                    os.kill(int(entry.name), signal.SIGKILL)


def echo_once(master: RosMaster, topic: str, timeout_s: float = 30.0) -> Optional[str]:
    out = master.run(["rostopic", "echo", "-n", "1", topic], timeout_s=timeout_s)
    return out.stdout if out.returncode == 0 else None
