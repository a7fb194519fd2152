"""`make demo`'s command starts the simulated graph, says how to stop it, and stops cleanly on Ctrl-C."""
import os
import re
import signal
import sys

import pytest

from helpers.procs import Proc, wait_for

pytestmark = pytest.mark.integration


def test_kite_up_sim_stops_cleanly_on_ctrl_c(tmp_path):
    # What `make demo` runs, less the browser window; Ctrl-C reaches the whole foreground group.
    proc = Proc([sys.executable, '-m', 'kite_tools.cli.main', 'up', '--profile', 'sim', '--headless'],
                name='kite_up', cwd=str(tmp_path))
    try:
        assert wait_for(lambda: 'Ctrl-C' in proc.output() or not proc.alive(), 90), proc.output()
        assert proc.alive(), proc.output()
        os.killpg(proc.pid, signal.SIGINT)
        rc = proc.wait(60)
    finally:
        if proc.alive():
            proc.stop(1)
    out = proc.output()
    assert rc == 0, out
    stopped = re.findall(r'stopped (\w+) \(exit (-?\d+)\)', out)
    names = [n for n, _ in stopped]
    assert names[:2] == ['controller', 'winch_driver'], out  # the safe order
    assert {'sim', 'estimator'} <= set(names), out
    assert all(code == '0' for _, code in stopped), out
