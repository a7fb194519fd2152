"""`kite up --profile sim|field`: start every node of a profile as its own process, wait until each is
up (the lifecycle driver configured and activated), watch them, and stop in the safe order."""
from __future__ import annotations

import signal
import sys
import time

from lifecycle_msgs.msg import Transition

from kite_common.yamlfile import ConfigError
from kite_control.bringup import processes
from kite_control.bringup.executables import find_executable
from kite_control.bringup.profile import load_profile


def add_up_arguments(parser) -> None:
    parser.add_argument('--profile', default='sim', help='profile name (sim, field) or a YAML file')
    parser.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: until Ctrl-C)')
    parser.add_argument('--startup-timeout', type=float, default=30.0, help='s to wait for every node')


class _Stop(Exception):
    pass


def _raise_stop(signum, _frame):
    raise _Stop(signal.Signals(signum).name)


def run_up(args) -> int:
    try:
        profile = load_profile(args.profile)
        exes = {n.name: find_executable(n.package, n.executable) for n in profile.nodes}
    except (ConfigError, LookupError) as exc:
        print(f'kite up: {exc}', file=sys.stderr)
        return 2
    from kite_control.bringup.ros_probe import GraphProbe  # rclpy only once the profile is good
    folder = processes.run_folder()
    print(f'kite up: profile {profile.path} ({profile.description}); node logs in {folder}')
    signal.signal(signal.SIGTERM, _raise_stop)
    signal.signal(signal.SIGINT, _raise_stop)
    runs, probe, code = [], None, 0
    try:
        probe = GraphProbe()
        for spec in profile.nodes:
            runs.append(processes.start(spec, exes[spec.name], folder))
        missing = probe.wait_for_nodes([n.name for n in profile.nodes], args.startup_timeout)
        if missing:
            print(f'kite up: not on the graph after {args.startup_timeout:.0f} s: {", ".join(missing)}')
            for r in runs:
                if r.spec.name in missing:
                    print(f'--- {r.spec.name} log ---\n{processes.tail(r.log_path)}')
            code = 1
            return code
        for spec in profile.nodes:
            if spec.lifecycle and not probe.configure_and_activate(spec.name):
                print(f'kite up: {spec.name} did not configure and activate; see {folder}/{spec.name}.log')
                code = 1
                return code
        print('kite up: graph up: ' + ', '.join(f'{r.spec.name} (pid {r.proc.pid})' for r in runs))
        print('kite up: press Ctrl-C to stop (controller first, then the driver, then the rest)')
        t_end = time.monotonic() + args.duration if args.duration > 0 else None
        while t_end is None or time.monotonic() < t_end:
            died = processes.dead(runs)
            if died:
                for r in died:
                    print(f'kite up: {r.spec.name} died (exit {r.proc.returncode}); making the graph safe')
                    print(processes.tail(r.log_path))
                code = 1
                break
            time.sleep(0.2)
    except _Stop as why:
        print(f'kite up: {why}: stopping')
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _shutdown(profile, runs, probe)
    return code


def _shutdown(profile, runs, probe) -> None:
    by_name = {r.spec.name: r for r in runs}
    for name in profile.shutdown_order:
        run = by_name.get(name)
        if run is None:
            continue
        if run.spec.lifecycle and run.alive and probe is not None:
            probe.lifecycle(name, Transition.TRANSITION_DEACTIVATE, timeout_s=2.0)
        rc = processes.stop(run)
        print(f'kite up: stopped {name} (exit {rc})')
    if probe is not None:
        probe.close()
