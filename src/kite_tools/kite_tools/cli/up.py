"""`kite up --profile sim|field`: start every node of a profile as its own process, wait until each is
up (the lifecycle driver configured and activated), watch them, and stop in the safe order.

--record DIR adds the recorder; --headless opens no browser (the console is still served);
--console-port P sets the console's port; --mode auto|adaptive starts the simulated glider airborne
and the controller in that cycle; --set NODE.PARAM=VALUE overrides a profile parameter.
A required node that dies is reported and the graph goes safe (controller STOP, driver e-stop),
then everything stops in the safe order and kite up exits 1.
"""
from __future__ import annotations

import signal
import sys
import time

from lifecycle_msgs.msg import Transition

from kite_common.yamlfile import ConfigError
from kite_tools.bringup import processes
from kite_tools.bringup.executables import find_executable
from kite_tools.bringup.options import MODES, RECORDER, OptionError, apply_options, console_url
from kite_tools.bringup.profile import load_profile


def add_up_arguments(parser) -> None:
    parser.add_argument('--profile', default='sim', help='profile name (sim, field) or a YAML file')
    parser.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: until Ctrl-C)')
    parser.add_argument('--startup-timeout', type=float, default=30.0, help='s to wait for every node')
    parser.add_argument('--record', metavar='DIR', help='record every topic into a bag folder under DIR')
    parser.add_argument('--headless', action='store_true', help='open no browser window (the console still runs)')
    parser.add_argument('--console-port', type=int, metavar='P', help="the console's HTTP port")
    parser.add_argument('--mode', choices=MODES, help='start airborne (sim) and cycle in this mode, no operator')
    parser.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                        help='override a parameter of the profile (repeatable)')


class _Stop(Exception):
    pass


def _raise_stop(signum, _frame):
    raise _Stop(signal.Signals(signum).name)


def _open_browser(profile) -> None:
    url = console_url(profile)
    if url is None:
        return
    import webbrowser
    try:
        opened = webbrowser.open(url, new=1)
    except Exception:  # no display, no browser: the console is still served
        opened = False
    print(f'kite up: console at {url}' + ('' if opened else ' (no browser opened)'))


def _wait_recorded(probe, name: str) -> None:
    missing = probe.wait_recorded(name, RECORDER, 5.0)
    if missing:
        print(f'kite up: the recorder has not subscribed to {", ".join(missing)} of {name} yet; going on')


def _print_graph(runs, probe) -> None:
    on_graph = set(probe.node_names())
    print('kite up: graph up:')
    for r in runs:
        state = 'running' if r.alive else f'exited {r.proc.returncode}'
        print(f'  {r.spec.name:16s} pid {r.proc.pid:<7d} {state:10s} {"on graph" if r.spec.name in on_graph else ""}'
              f'{"  (lifecycle: active)" if r.spec.lifecycle else ""}')


def run_up(args) -> int:
    try:
        profile = apply_options(load_profile(args.profile), args.record, args.console_port, args.mode, args.set)
        exes = {n.name: find_executable(n.package, n.executable) for n in profile.nodes}
    except (ConfigError, LookupError, OptionError) as exc:
        print(f'kite up: {exc}', file=sys.stderr)
        return 2
    from kite_tools.bringup.ros_probe import GraphProbe  # rclpy only once the profile is good
    folder = processes.run_folder()
    print(f'kite up: profile {profile.path} ({profile.description}); node logs in {folder}', flush=True)
    signal.signal(signal.SIGTERM, _raise_stop)
    signal.signal(signal.SIGINT, _raise_stop)
    runs, probe, code = [], None, 0
    try:
        probe = GraphProbe()
        for spec in profile.nodes:
            runs.append(processes.start(spec, exes[spec.name], folder, parameters=profile.parameters_of(spec)))
        missing = probe.wait_for_nodes([n.name for n in profile.nodes], args.startup_timeout)
        if missing:
            print(f'kite up: not on the graph after {args.startup_timeout:.0f} s: {", ".join(missing)}')
            for r in runs:
                if r.spec.name in missing:
                    print(f'--- {r.spec.name} log ---\n{processes.tail(r.log_path)}')
            code = 1
            return code
        for spec in profile.nodes:
            # let the recorder subscribe before the first message: to the publishers the node has before its
            # configure (the driver's /winch/sensors: it publishes readings once configured) and after it
            wait = ((lambda name=spec.name: _wait_recorded(probe, name)) if profile.has(RECORDER) else None)
            if spec.lifecycle and not probe.configure_and_activate(spec.name, before_activate=wait,
                                                                   before_configure=wait):
                print(f'kite up: {spec.name} did not configure and activate; see {folder}/{spec.name}.log')
                code = 1
                return code
        _print_graph(runs, probe)
        if not args.headless:
            _open_browser(profile)
        elif profile.has('console'):
            print(f'kite up: console served at {console_url(profile)} (headless: no browser opened)')
        print('kite up: press Ctrl-C to stop (controller first, then the driver, then the rest)', flush=True)
        code = _watch(runs, probe, args.duration)
    except _Stop as why:
        print(f'kite up: {why}: stopping', flush=True)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _shutdown(profile, runs, probe)
    return code


def _watch(runs, probe, duration_s: float) -> int:
    """Until the duration ends: a required node that dies makes the graph safe and ends the run."""
    t_end = time.monotonic() + duration_s if duration_s > 0 else None
    reported = set()
    while t_end is None or time.monotonic() < t_end:
        for r in processes.dead(runs):
            if r.spec.name in reported:
                continue
            reported.add(r.spec.name)
            print(f'kite up: {r.spec.name} died (exit {r.proc.returncode}); last lines of its log:')
            print(processes.tail(r.log_path), flush=True)
            if r.spec.required:
                for line in probe.make_safe(f'kite up: {r.spec.name} died'):
                    print(f'kite up: {line}', flush=True)
                return 1
            print(f'kite up: {r.spec.name} is not required: carrying on without it', flush=True)
        time.sleep(0.2)
    print(f'kite up: duration {duration_s:g} s over: stopping', flush=True)
    return 0


def _shutdown(profile, runs, probe) -> None:
    by_name = {r.spec.name: r for r in runs}
    controller = by_name.get('controller')
    if controller is not None and controller.alive and probe is not None:
        # the controller ramps the drives down itself (Figure 10.12) before it goes away
        for line in probe.make_safe('kite up: shutdown', controller=True, driver=False):
            print(f'kite up: {line}', flush=True)
    for name in profile.shutdown_order:
        run = by_name.get(name)
        if run is None:
            continue
        if run.spec.lifecycle and run.alive and probe is not None:
            probe.lifecycle(name, Transition.TRANSITION_DEACTIVATE, timeout_s=2.0)
        rc = processes.stop(run)
        print(f'kite up: stopped {name} (exit {rc})', flush=True)
    if probe is not None:
        probe.close()
