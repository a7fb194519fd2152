"""Winch driver benchmark: command-to-pulse latency, sensor publish rate, watchdog and e-stop reaction.

Runs the real driver process (sim backend) against a stand-in for the sim's hardware seam (125 Hz
encoder and analog, as kite_sim publishes) and a 50 Hz command publisher with irregular phase, all
in one ROS domain of its own. Also times the plain-Python core per call. Writes
docs/benchmarks/driver.json. Run from the repo root with env.sh sourced (make bench).
"""
from __future__ import annotations

import json
import os
import random
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'tests'))
sys.path.insert(0, os.path.join(ROOT, 'tests', 'driver'))
sys.path.insert(0, os.path.join(ROOT, 'tests', 'reliability'))
os.environ['ROS_DOMAIN_ID'] = os.environ.get('KITE_BENCH_DOMAIN_ID', str(180 + os.getpid() % 40))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from seam import FakeSeam  # noqa: E402

from kite_common.qos import STREAM  # noqa: E402
from kite_common.timeutil import stamp_to_s  # noqa: E402
from kite_interfaces.msg import HwServo, WinchCommand, WinchSensors  # noqa: E402
from kite_interfaces.srv import EStop  # noqa: E402
from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage  # noqa: E402
from kite_winch_driver.backends.base import Backend  # noqa: E402
from kite_winch_driver.core import DriverCore  # noqa: E402

from helpers.procs import start_node  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

OUT = os.path.join(ROOT, 'docs', 'benchmarks', 'driver.json')
PERF_MD = os.path.join(ROOT, 'docs', 'perf', 'driver.md')
LATENCY_S = 30.0
REPS = 15
LOAD_S = 180.0          # --auto-under-load: AUTO with LOAD_PROCS busy loops for this long
LOAD_PROCS = 4


def pct(values, q):
    v = sorted(values)
    return v[min(len(v) - 1, int(round(q / 100.0 * (len(v) - 1))))] if v else float('nan')


def summary_ms(values):
    return {'n': len(values), 'p50_ms': round(pct(values, 50) * 1e3, 2), 'p99_ms': round(pct(values, 99) * 1e3, 2),
            'max_ms': round(max(values) * 1e3, 2) if values else None}


class Commander:
    """Publishes WinchCommand from the bench node; records the publish time of each distinct voltage."""

    def __init__(self, w):
        self.node = w.node
        self.pub = self.node.create_publisher(WinchCommand, '/winch/command', 10)
        self.seq = 0
        self.sent = {}          # expected main pulse (rounded) -> publish time (s, ROS clock)

    def send(self, main_v, arm=True):
        self.seq += 1
        msg = WinchCommand(main_voltage_v=main_v, storage_voltage_v=0.0, sequence=self.seq, arm=arm)
        t = time.time()
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
        self.pub.publish(msg)
        return t


def cpu_seconds(pid):
    """User + system CPU time of a process, s (Linux /proc)."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait(pred, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(0.002)
    return pred()


def bench_process():
    w = Watcher('bench_driver')
    w.subscribe(HwServo, '/hw/servo', qos=STREAM, keep=200000)        # depth 50: the bench must not drop
    w.subscribe(WinchSensors, '/winch/sensors', qos=STREAM, keep=200000)
    seam = FakeSeam(w)
    driver = start_node('kite_winch_driver', 'winch_driver', '-p', 'pulse_slew_us_per_s:=100000.0')
    cmd = Commander(w)
    results = {}
    try:
        if not w.wait_for_node('winch_driver', 30.0):
            raise RuntimeError('driver did not start:\n' + driver.output())
        # --- A: command-to-pulse latency, commands at 50 Hz with random phase against the frames
        levels = [1.0 + 0.25 * i for i in range(40)]        # distinct pulses 1520.8 .. 1906 us
        end = time.monotonic() + 5.0
        while time.monotonic() < end and not (w.last('/hw/servo') and w.last('/hw/servo').main_pulse_us > 1501):
            cmd.send(1.0)
            time.sleep(0.02)
        sent = []
        cpu0 = cpu_seconds(driver.pid)
        n_servo0, n_sens0, enc0 = w.count('/hw/servo'), w.count('/winch/sensors'), seam.position
        t_start = time.monotonic()
        i = 0
        while time.monotonic() - t_start < LATENCY_S:
            v = levels[i % len(levels)]
            sent.append((cmd.send(v), time.monotonic(), 1500.0 + 500.0 * v / 24.0))
            i += 1
            time.sleep(0.02 + random.uniform(0.0, 0.007))
        duration = time.monotonic() - t_start
        cpu = cpu_seconds(driver.pid) - cpu0
        time.sleep(0.1)
        servo = list(w.messages['/hw/servo'])[n_servo0:]
        arrivals = list(w.arrivals['/hw/servo'])[n_servo0:]
        driver_lat, e2e_lat = [], []
        j = 0
        for t_pub, mono_pub, pulse in sent:
            # the first frame at or after the publish that carries this command's pulse
            while j < len(servo) and stamp_to_s(servo[j].header.stamp) < t_pub:
                j += 1
            for k in range(j, min(j + 5, len(servo))):
                if abs(servo[k].main_pulse_us - pulse) < 0.05:
                    driver_lat.append(stamp_to_s(servo[k].header.stamp) - t_pub)
                    e2e_lat.append(arrivals[k] - mono_pub)
                    break
        sensors = list(w.messages['/winch/sensors'])[n_sens0:]
        events = {m.encoder_events for m in sensors}
        encoder_sent = (seam.position - enc0) // 20       # same window: both read after the 0.1 s drain
        results['command_to_pulse'] = {
            'commands': len(sent), 'matched': len(driver_lat),
            'publish_to_frame': summary_ms(driver_lat),
            'publish_to_received_pulse': summary_ms(e2e_lat),
            'note': 'publish time -> stamp of the first HwServo frame carrying the command; includes waiting '
                    'for the next 20 ms frame (uniform 0-20 ms)'}
        results['sensor_publish'] = {
            'duration_s': round(duration, 2), 'encoder_events_sent': encoder_sent,
            'winch_sensors_messages': len(sensors), 'distinct_encoder_events_published': len(events),
            'rate_hz': round(len(sensors) / duration, 1),
            'driver_cpu_percent_of_one_core': round(100.0 * cpu / duration, 1),
            'encoder_event_coverage': round(len(events) / max(1, encoder_sent), 4)}
        # --- C: watchdog reaction after the commands stop
        wd, wd_rx = [], []
        for _ in range(REPS):
            t_last = None
            for _k in range(10):
                t_last, mono_last = cmd.send(6.0), time.monotonic()
                time.sleep(0.02)
            if not wait(lambda: abs(w.last('/hw/servo').main_pulse_us - 1625.0) < 0.1, 3.0):
                continue
            n0 = w.count('/hw/servo')
            if not wait(lambda n0=n0: any(m.main_pulse_us == 1500.0 for m in w.messages['/hw/servo'][n0:]), 3.0):
                continue
            k = next(i for i, m in enumerate(w.messages['/hw/servo']) if i >= n0 and m.main_pulse_us == 1500.0)
            wd.append(stamp_to_s(w.messages['/hw/servo'][k].header.stamp) - t_last)
            wd_rx.append(w.arrivals['/hw/servo'][k] - mono_last)
        results['watchdog_reaction'] = dict(summary_ms(wd), timeout_ms=100.0,
                                            note='last command publish -> first neutral HwServo stamp')
        results['watchdog_received'] = dict(summary_ms(wd_rx), note='last command publish -> first neutral '
                                            'HwServo arriving at a subscriber (where the sim would be)')
        # --- D: e-stop reaction
        client = w.node.create_client(EStop, '/winch_driver/estop')
        client.wait_for_service(timeout_sec=10.0)
        es, es_driver = [], []
        for _ in range(REPS):
            for _k in range(10):
                cmd.send(6.0)
                time.sleep(0.02)
            if not wait(lambda: abs(w.last('/hw/servo').main_pulse_us - 1625.0) < 0.1, 3.0):
                continue
            n0 = w.count('/hw/servo')
            t_call = time.time()
            fut = client.call_async(EStop.Request(rearm=False, origin='bench'))
            wait(fut.done, 5.0)
            found = re.search(r'\(([0-9.]+) ms after the request', fut.result().message) if fut.done() else None
            if found:
                es_driver.append(float(found.group(1)) / 1e3)
            if wait(lambda n0=n0: any(m.main_pulse_us == 1500.0 for m in w.messages['/hw/servo'][n0:]), 3.0):
                first = next(m for m in w.messages['/hw/servo'][n0:] if m.main_pulse_us == 1500.0)
                es.append(stamp_to_s(first.header.stamp) - t_call)
            fut = client.call_async(EStop.Request(rearm=True, origin='bench'))
            wait(fut.done, 5.0)
        results['estop_reaction'] = dict(summary_ms(es), note='service call -> first neutral HwServo stamp')
        results['estop_driver_side'] = dict(summary_ms(es_driver), note='request callback entered -> neutral '
                                            'HwServo published (the driver measures it, says it in the answer)')
    finally:
        w.close()
        driver.stop()
    return results


BUSY_LOOP = 'import time\nend = time.monotonic() + {s}\nwhile time.monotonic() < end:\n    pass\n'


def bench_auto_under_load(duration_s=LOAD_S, n_load=LOAD_PROCS):
    """The whole simulated graph (sim, driver, estimator, controller, bridge) in AUTO while n_load busy Python
    loops compete for the 2 CPUs: every driver fault it raises, with its cause (none is expected)."""
    from rel_graph import Graph

    from kite_interfaces.msg import ControllerStatus as CS
    g = Graph('/tmp', record=False).start('bench_driver_load')
    loads, faults, rearms = [], [], 0
    try:
        g.wait_cycling(240.0)
        load0 = os.getloadavg()[0]
        loads = [subprocess.Popen([sys.executable, '-c', BUSY_LOOP.format(s=duration_s + 5)])
                 for _ in range(n_load)]
        log0 = len(g.procs['winch_driver'].output())
        t0 = time.monotonic()
        cycles0 = g.w.last('/controller/status').cycle_count
        lo, hi = os.getloadavg()[0], os.getloadavg()[0]
        while time.monotonic() - t0 < duration_s:
            time.sleep(1.0)
            la = os.getloadavg()[0]
            lo, hi = min(lo, la), max(hi, la)
            st = g.w.last('/controller/status')
            if st.mode != CS.MODE_AUTO:        # an operator would re-arm: do so, so the run goes on
                out = g.procs['winch_driver'].output()[log0:]
                faults.append({'t_s': round(time.monotonic() - t0, 1), 'controller': st.last_transition_reason,
                               'driver_log': re.findall(r'fault [A-Z_]+: [^\n]*', out)})
                log0 += len(out)
                g.w.wait_for(lambda: g.estop(rearm=True).success, 60.0)
                g.set_mode(CS.MODE_STOP)
                g.w.wait_for(lambda: g.set_mode(CS.MODE_AUTO).accepted, 60.0)
                rearms += 1
        out = g.procs['winch_driver'].output()
        driver_faults = re.findall(r'fault ([A-Z_]+): ([^\n]*)', out)
        cycles = g.w.last('/controller/status').cycle_count - cycles0
    finally:
        for p in loads:
            p.kill()
            p.wait()
        g.stop()
    by_kind = {}
    for kind, _cause in driver_faults:
        by_kind[kind] = by_kind.get(kind, 0) + 1
    return {'duration_s': duration_s, 'busy_loops': n_load, 'loadavg_1min_before_load': round(load0, 2),
            'loadavg_1min_range': [round(lo, 2), round(hi, 2)], 'pumping_cycles': cycles,
            'driver_faults_by_kind': by_kind, 'driver_fault_causes': [f'{k}: {c}' for k, c in driver_faults][:20],
            'controller_left_auto': faults, 'rearms': rearms,
            'note': 'sim (SCHED_FIFO 10), driver (30), estimator and controller (20), bridge; busy loops are '
                    'SCHED_OTHER python processes; every driver fault counted (COMMAND_STALE included)'}


class NullBackend(Backend):
    name = 'null'

    def configure(self, settings, sink, node=None):
        pass

    def activate(self):
        pass

    def write(self, main_pulse_us, storage_pulse_us):
        pass

    def go_safe(self):
        pass

    def close(self):
        pass


def bench_core(n=20000):
    t = [0.0]
    core = DriverCore(NullBackend(), clock=lambda: t[0])
    core.activate()
    batt = sensor_v_from_1135_voltage(24.0)
    frame, cmd, sensor = [], [], []
    for i in range(n):
        t[0] += 0.004
        a = time.perf_counter()
        core.on_analog(ratio_from_1122_current(5.0 + 0.1 * (i % 3)), 0.5, batt)   # a noisy sensor, not stuck
        core.on_encoder(i, 1, 4.0, t[0])
        b = time.perf_counter()
        core.command(6.0, 0.0, True, i)
        c = time.perf_counter()
        core.frame()
        d = time.perf_counter()
        sensor.append(b - a)
        cmd.append(c - b)
        frame.append(d - c)

    def us(v):
        return {'p50_us': round(pct(v, 50) * 1e6, 1), 'p99_us': round(pct(v, 99) * 1e6, 1)}
    return {'calls': n, 'sensor_event': us(sensor), 'command': us(cmd), 'frame': us(frame)}


def _ms(fig):
    return f"{fig['p50_ms']} / {fig['p99_ms']} / {fig['max_ms']} ms"


def render(r):
    """docs/perf/driver.md from the figures of this run (so the page never quotes an unmeasured number)."""
    c, s, wd, es, core, m = (r['command_to_pulse'], r['sensor_publish'], r['watchdog_reaction'],
                             r['estop_reaction'], r['core_in_process'], r['machine'])
    wdr, esd = r['watchdog_received'], r['estop_driver_side']
    p2f, p2r = c['publish_to_frame'], c['publish_to_received_pulse']
    per_call = ' / '.join(f"{core[k]['p50_us']} ({core[k]['p99_us']})" for k in ('sensor_event', 'command', 'frame'))
    rows = [
        ('command publish -> servo frame carrying it (driver stamp), p50 / p99 / max',
         f"{_ms(p2f)} ({p2f['n']} of {c['commands']} commands matched)",
         'one R/C frame = 20 ms: a command waits 0-20 ms (mean 10) for the next frame by design; '
         'the thesis loop ran at ~10 Hz (Simulink, 8.8)'),
        ('command publish -> pulse received by a subscriber (end to end), p50 / p99 / max', _ms(p2r),
         'as above, plus DDS delivery to the sim'),
        ('driver core per call (plain Python, in process): sensor event / command / frame, p50 (p99)',
         f'{per_call} us', '"a small fraction of 20 ms" (DESIGN.md 9)'),
        ('/winch/sensors rate',
         f"{s['rate_hz']} Hz ({s['winch_sensors_messages']} messages in {s['duration_s']} s; "
         f"{s['distinct_encoder_events_published']} distinct encoder events of {s['encoder_events_sent']} sent "
         f"= {s['encoder_event_coverage']})",
         'encoder events <= 125 Hz (1047, 8 ms); DESIGN.md asks >= 100 Hz in sim; the stand-in seam is '
         'itself a Python timer, its achieved rate is the ceiling'),
        ('driver process CPU while doing this (sensors + 50 Hz commands + frames)',
         f"{s['driver_cpu_percent_of_one_core']} % of one core", 'the 2-core machine it shares'),
        (f"watchdog: last command -> first neutral frame, p50 / p99 / max ({wd['n']} trials)", _ms(wd),
         "timeout 100 ms + one 20 ms frame; diff_drive_controller's default is 500 ms"),
        (f"watchdog: last command -> first neutral frame received by a subscriber (the sim's side), p50 / p99 / "
         f"max ({wdr['n']} trials)", _ms(wdr), 'acceptance: 100 ms + one 20 ms frame = 120 ms'),
        (f"e-stop: service call -> first neutral frame, p50 / p99 / max ({es['n']} trials)", _ms(es),
         'one 20 ms frame (neutral is written inside the service call); includes the DDS service round trip'),
        (f"e-stop, driver side: request callback entered -> neutral frame published, p50 / p99 / max "
         f"({esd['n']} trials)", _ms(esd), 'one 20 ms frame'),
    ]
    table = '\n'.join(f'| {a} | {b} | {c_} |' for a, b, c_ in rows)
    return f"""# Winch driver performance

Measured by `benchmarks/bench_driver.py` (`make bench`; figures in `docs/benchmarks/driver.json`;
this page is rewritten by each run). Set-up: the real `winch_driver` process (sim backend, slew limit
raised so a step shows at once) against a stand-in of kite_sim's hardware seam publishing
`/hw/encoder` and `/hw/analog` at 125 Hz, commands at 50 Hz with a random 0-7 ms extra phase, all on
one machine ({m['cpus']} CPUs; 1-min load average {m['loadavg_1min_before']} before and
{m['loadavg_1min_after']} after the run: other engineers' tests share the machine, so the tails show
the machine's scheduling more than the driver's work).

| figure | measured | compare with |
| --- | --- | --- |
{table}

Times are message stamps on one machine clock: the driver stamps each HwServo when it computes it,
the bench stamps each command when it publishes it. The watchdog is a timer reset by every command,
so it fires 101 ms after the last command was received instead of waiting for the next frame; the
tail beyond that is scheduling delay of the driver process. tests/driver asserts the same bounds with
a load allowance and prints the figure of each run.
""" + render_load(r.get('auto_under_load')) + render_runs(r.get('auto_under_load_runs', []))


def render_runs(runs):
    if not runs:
        return ''
    rows = '\n'.join(f"| {x['utc']} | {x['busy_loops']} x {x['duration_s']:g} s | "
                     f"{x['loadavg_1min_range'][0]}-{x['loadavg_1min_range'][1]} | "
                     f"{', '.join(f'{k} x{n}' for k, n in x['driver_faults_by_kind'].items()) or 'none'} |"
                     for x in runs)
    return f"""
Every such run so far (the table above is the last):

| run ended (UTC) | load | 1-min load average | driver faults |
| --- | --- | --- | --- |
{rows}
"""


def render_load(a):
    if not a:
        return '\nAUTO under load: not measured in this run (`bench_driver.py --auto-under-load`).\n'
    kinds = ', '.join(f'{k} x{n}' for k, n in a['driver_faults_by_kind'].items()) or 'none'
    causes = '\n'.join(f'- {c}' for c in a['driver_fault_causes']) or '- none'
    left = '; '.join(f"{f['t_s']} s: {f['controller']}" for f in a['controller_left_auto']) or 'it did not'
    false = sum(n for k, n in a['driver_faults_by_kind'].items() if k in ('STORAGE_OVERSPEED', 'ENCODER_STALE'))
    before = (f'{false} STORAGE_OVERSPEED / ENCODER_STALE (the load-induced false trips of docs/reliability.md '
              'defect 1: 10 in 600 s at load 11-16 before this round, 9 of them these two kinds)')
    return f"""
## AUTO under artificial CPU load (false trips)

`bench_driver.py --auto-under-load`: the whole simulated graph (rel_graph.Graph: sim, driver, estimator,
controller, bridge; no recorder) cycling in AUTO, then {a['busy_loops']} Python busy loops (SCHED_OTHER)
for {a['duration_s']:g} s on the {os.cpu_count()}-CPU machine. 1-min load average {a['loadavg_1min_before_load']}
before the loops, {a['loadavg_1min_range'][0]}-{a['loadavg_1min_range'][1]} during.

| figure | measured | compare with |
| --- | --- | --- |
| driver faults raised (all kinds) | {sum(a['driver_faults_by_kind'].values())} ({kinds}) | {before} |
| controller left AUTO / operator re-arms | {len(a['controller_left_auto'])} / {a['rearms']} | 0 |
| controller cycle_count at the end minus at the start | {a['pumping_cycles']} | (a re-arm restarts AUTO) |

The driver's causes, in order (each is what it measured; none was injected):

{causes}

Why the controller left AUTO: {left}. A MAIN_OVERCURRENT here is a real reading above 29 A (the 1122
says so for 4 readings in a row), not a scheduling artefact: either the controller's demand (until it
limits its voltage so the current stays below 29 A) or the neutral after another trip (at neutral the
Sabertooth brakes; a glider pulling the drum then drives a braking current through the motor).
"""


def main():
    t0 = time.monotonic()
    if '--render' in sys.argv:                # the page again from the stored figures
        with open(OUT) as f:
            results = json.load(f)
        with open(PERF_MD, 'w') as f:
            f.write(render(results))
        return 0
    if '--auto-under-load' in sys.argv:       # merged into the figures of the last full run
        with open(OUT) as f:
            results = json.load(f)
        run = bench_auto_under_load()
        run['utc'] = time.strftime('%Y-%m-%d %H:%M', time.gmtime())
        results['auto_under_load'] = run
        results.setdefault('auto_under_load_runs', []).append(
            {k: run[k] for k in ('utc', 'duration_s', 'busy_loops', 'loadavg_1min_range', 'driver_faults_by_kind')})
        with open(OUT, 'w') as f:
            json.dump(results, f, indent=2)
        with open(PERF_MD, 'w') as f:
            f.write(render(results))
        print(json.dumps(results['auto_under_load'], indent=2))
        return 0
    load_before = os.getloadavg()
    previous = {}
    if os.path.exists(OUT):
        with open(OUT) as f:
            previous = json.load(f)
    results = {'core_in_process': bench_core()}
    for key in ('auto_under_load', 'auto_under_load_runs'):
        if key in previous:
            results[key] = previous[key]
    results.update(bench_process())
    results['machine'] = {'cpus': os.cpu_count(), 'loadavg_1min_before': round(load_before[0], 2),
                          'loadavg_1min_after': round(os.getloadavg()[0], 2)}
    results['wall_s'] = round(time.monotonic() - t0, 1)
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, 'w') as f:
        json.dump(results, f, indent=2)
    with open(PERF_MD, 'w') as f:
        f.write(render(results))
    print(json.dumps(results, indent=2))
    return 0 if results['command_to_pulse']['matched'] else 1


if __name__ == '__main__':
    raise SystemExit(main())
