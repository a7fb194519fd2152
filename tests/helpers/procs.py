"""Start node executables as real OS processes, and stop them; every wait has a deadline."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from typing import Callable, List, Optional

from ament_index_python.packages import get_package_prefix


def kite_cli() -> str:
    """The `kite` command of this venv (PATH's as a fallback)."""
    exe = os.path.join(os.path.dirname(sys.executable), 'kite')
    return exe if os.path.exists(exe) else 'kite'


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def executable(package: str, name: str) -> str:
    """The installed executable, where `ros2 run` finds it: install/<pkg>/lib/<pkg>/<name>."""
    return os.path.join(get_package_prefix(package), 'lib', package, name)


class Proc:
    def __init__(self, cmd: List[str], env: Optional[dict] = None, name: str = '', cwd: Optional[str] = None):
        self.name = name or os.path.basename(cmd[0])
        self.log = tempfile.NamedTemporaryFile(prefix=f'kite-test-{self.name}-', suffix='.log', delete=False)
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                     env=dict(os.environ, **(env or {})), start_new_session=True, cwd=cwd)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        self.log.flush()
        with open(self.log.name, 'rb') as f:
            return f.read().decode(errors='replace')

    def signal(self, sig: int) -> None:
        if self.alive():
            self.proc.send_signal(sig)

    def wait(self, timeout_s: float) -> Optional[int]:
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout_s: float = 5.0) -> Optional[int]:
        """SIGINT and wait; SIGKILL the whole session if it does not go."""
        self.signal(signal.SIGINT)
        rc = self.wait(timeout_s)
        if rc is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(5)
        return rc


def start_node(package: str, name: str, *ros_args: str, env: Optional[dict] = None) -> Proc:
    cmd = [executable(package, name)]
    if ros_args:
        cmd += ['--ros-args', *ros_args]
    return Proc(cmd, env=env, name=name)


def wait_for(predicate: Callable[[], bool], timeout_s: float, poll_s: float = 0.02,
             step: Optional[Callable[[], None]] = None) -> bool:
    """Poll predicate until true or the deadline; `step` (e.g. spin_once) runs between polls."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if step:
            step()
        else:
            time.sleep(poll_s)
    return predicate()
