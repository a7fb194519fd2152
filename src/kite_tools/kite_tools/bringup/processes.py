"""Start, watch and stop node processes (plain Python: subprocess and signals)."""
from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass
from typing import Any, Dict, List, Optional

import yaml

from kite_tools.bringup.profile import NodeSpec


@dataclass
class Running:
    spec: NodeSpec
    proc: subprocess.Popen
    log_path: str

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None


def params_file(spec: NodeSpec, folder: str, parameters: Optional[Dict[str, Any]] = None) -> str:
    path = os.path.join(folder, f'{spec.name}.params.yaml')
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump({spec.name: {'ros__parameters': spec.parameters if parameters is None else parameters}}, f)
    return path


def start(spec: NodeSpec, executable: str, folder: str, extra_env: Optional[Dict[str, str]] = None,
          parameters: Optional[Dict[str, Any]] = None) -> Running:
    """Start one node in its own session, so the terminal's Ctrl-C reaches only `kite up`,
    which then stops the nodes in the safe order. parameters: the node's, with the profile's winch block."""
    cmd = [executable, '--ros-args', '-r', f'__node:={spec.name}']
    params = spec.parameters if parameters is None else parameters
    if params:
        cmd += ['--params-file', params_file(spec, folder, params)]
    log_path = os.path.join(folder, f'{spec.name}.log')
    log = open(log_path, 'ab')
    env = dict(os.environ, **(extra_env or {}))
    env.setdefault('PYTHONUNBUFFERED', '1')
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=env, start_new_session=True)
    log.close()
    return Running(spec, proc, log_path)


def stop(run: Running, timeout_s: float = 5.0) -> int:
    """SIGINT, then SIGTERM, then SIGKILL, each given timeout_s; returns the exit code."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if not run.alive:
            break
        try:
            run.proc.send_signal(sig)
        except ProcessLookupError:
            break
        try:
            run.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            continue
    return run.proc.wait()


def tail(path: str, lines: int = 15) -> str:
    try:
        with open(path, 'rb') as f:
            return b''.join(f.readlines()[-lines:]).decode(errors='replace')
    except OSError:
        return ''


def run_folder() -> str:
    return tempfile.mkdtemp(prefix='kite-up-')


def wait_until(predicate, timeout_s: float, poll_s: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(poll_s)
    return predicate()


def dead(runs: List[Running]) -> List[Running]:
    return [r for r in runs if not r.alive]
