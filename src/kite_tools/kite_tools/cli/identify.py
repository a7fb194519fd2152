"""`kite identify BAG`: the winch's R, K_e, K_t, b and J from a recorded test (thesis Chapter 9),
with the quality of each fit; `kite identify --sequence` prints the Figure 9.3 voltage steps, and
with --run drives them on /winch/command (start the driver and the recorder, not the controller)."""
from __future__ import annotations

import json
import sys
import time

from kite_control.bag.storage import BagError
from kite_model.contract import FAULT_NAMES, flag_names
from kite_tools.analysis import identification_sequence as test_sequence

ARM_TIMEOUT_S = 10.0   # the driver's arming, seen on its /winch/sensors, must come within this


def add_identify_arguments(parser) -> None:
    parser.add_argument('bag', nargs='?', help='bag folder or .mcap file of a test run')
    parser.add_argument('--sequence', action='store_true', help='print the Figure 9.3 test sequence')
    parser.add_argument('--run', action='store_true', help='with --sequence: publish it on /winch/command')
    parser.add_argument('--rate-hz', type=float, default=50.0, help='command rate for --run')
    parser.add_argument('--loaded', action='store_true',
                        help='with --run: the storage drive steps 0/+4/-4 V as a known load (needs the tension or '
                             'the storage coupling to be known: the simulator)')
    parser.add_argument('--sim-release', action='store_true',
                        help='with --run on the simulator: part the tether first (/sim/inject_fault cable_break), '
                             'the simulated "tether off the capstan"')
    parser.add_argument('--gear-ratio', type=float, default=None, help='GR (default: the thesis chain 48/14)')
    parser.add_argument('--capstan-radius-m', type=float, default=None, help='CR (default 0.021 m)')
    parser.add_argument('--settle-s', type=float, default=0.5, help='s after a step before the motor is settled')
    parser.add_argument('--max-delay-s', type=float, default=0.0,
                        help='also fit a command-to-motor delay up to this, s (trades off against J: off by default)')
    parser.add_argument('--no-load', action='store_true',
                        help='ignore the storage drive as a known load (the no-load analysis: K_t = K_e assumed)')
    parser.add_argument('--json', action='store_true', help='print the result as JSON')


def _winch_ratio(args) -> float:
    from kite_model.winch import THESIS_WINCH
    gr = args.gear_ratio or THESIS_WINCH.gear_ratio
    cr = args.capstan_radius_m or THESIS_WINCH.capstan_radius_m
    if gr <= 0 or cr <= 0:
        raise ValueError(f'gear ratio {gr} and capstan radius {cr} m must be > 0')
    return gr / cr


def run_identify(args) -> int:
    if args.sequence:
        print(f'Figure 9.3 test sequence ({test_sequence.duration_s():.0f} s, storage drive off); '
              'run with the tether off the capstan:')
        print(test_sequence.table())
        return _run_sequence(args) if args.run else 0
    if not args.bag:
        print('kite identify: give a BAG, or --sequence', file=sys.stderr)
        return 2
    from kite_control.bag.mcap_reader import open_bag
    from kite_tools.analysis.identify import identify
    from kite_tools.analysis.winch_record import record_from_bag
    try:
        bag = open_bag(args.bag)
        rec = record_from_bag(bag, False if args.no_load else None)
        got = identify(rec, _winch_ratio(args), args.settle_s, args.max_delay_s)
    except (BagError, ValueError) as exc:
        print(f'kite identify: {exc}', file=sys.stderr)
        return 2
    except ArithmeticError as exc:  # degenerate data (e.g. the motor never turned): say so, no traceback
        print(f'kite identify: {args.bag}: the fits failed ({type(exc).__name__}: {exc}); did the motor turn? '
              'check the driver was armed (fault_flags on /winch/sensors)', file=sys.stderr)
        return 2
    for p in bag.problems:
        print(f'kite identify: warning: {p}', file=sys.stderr)
    if args.json:
        print(json.dumps(got.as_dict(), indent=2))
        return 0
    print(f'R   = {got.resistance_ohm:.4f} ohm        (steady-state regression, eq 9.2-9.4)')
    print(f'K_e = {got.k_e_vs_per_rad:.5f} V*s/rad')
    print(f'K_t = {got.k_t_nm_per_a:.5f} N*m/A      (torque regression, eq 9.5)')
    print(f'b   = {got.friction_nms_per_rad:.3e} N*m*s/rad')
    print(f'J   = {got.inertia_kgm2:.3e} kg*m^2     (output-error fit, eq 9.1)')
    for name, q in got.quality.items():
        extra = f', command delay {1000 * q["delay_s"]:.0f} ms' if 'delay_s' in q else ''
        print(f'  {name}: R^2 {q["r2"]:.4f}, RMS residual {q["rms_residual"]:.4g}, {q["samples"]} samples{extra}')
    for n in got.notes:
        print(f'  note: {n}')
    return 0


def _run_sequence(args) -> int:
    import rclpy
    from rclpy.node import Node

    from kite_common.qos import STREAM
    from kite_interfaces.msg import WinchCommand, WinchSensors
    rclpy.init(args=[])
    node = Node('kite_identify_sequence')
    pub = node.create_publisher(WinchCommand, '/winch/command', STREAM)
    driver = {}      # the driver's newest fault_flags: the sequence starts only once it is armed
    node.create_subscription(WinchSensors, '/winch/sensors', lambda m: driver.update(flags=int(m.fault_flags)), STREAM)
    if args.sim_release and not _sim_release(node):
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    if pub.get_subscription_count() == 0:
        print('kite identify: nobody subscribes to /winch/command (is the winch driver running?)', file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown()
        return 1
    period, seq = 1.0 / args.rate_hz, 0

    def send(volts: float, storage: float, arm: bool) -> None:
        nonlocal seq
        msg = WinchCommand(main_voltage_v=volts, storage_voltage_v=storage, sequence=seq, arm=arm)
        msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        seq += 1

    def wait_until(t_next: float) -> None:
        while True:
            left = t_next - time.monotonic()
            if left <= 0.0:
                return
            rclpy.spin_once(node, timeout_sec=left)

    try:
        # zero volts with arm=true until the driver's own readings say armed: the recorder's subscription can
        # match before the driver's, and commands sent before that are lost, with them the arming
        t_arm, armed = time.monotonic(), False
        while time.monotonic() - t_arm < ARM_TIMEOUT_S and not armed:
            send(0.0, 0.0, True)
            wait_until(t_arm + seq * period)
            armed = driver.get('flags') == 0
        if not armed:
            why = (', '.join(flag_names(driver['flags'], FAULT_NAMES)) if 'flags' in driver
                   else 'no /winch/sensors from the driver')
            print(f'kite identify: the driver did not arm within {ARM_TIMEOUT_S:g} s ({why}); nothing was driven',
                  file=sys.stderr)
            return 1
        t0, end, start_seq = time.monotonic(), test_sequence.duration_s(), seq
        while True:
            t = time.monotonic() - t0
            send(test_sequence.voltage_at(t), test_sequence.storage_voltage_at(t) if args.loaded else 0.0, False)
            if t > end:
                break
            wait_until(t0 + (seq - start_seq) * period)
            if driver['flags'] != 0:
                print(f'kite identify: the driver holds neutral at {t:.1f} s of the sequence '
                      f'({", ".join(flag_names(driver["flags"], FAULT_NAMES))}); stopped', file=sys.stderr)
                send(0.0, 0.0, False)
                return 1
        print(f'kite identify: sequence done ({seq - start_seq} commands); now run kite identify on the bag')
    except KeyboardInterrupt:
        send(0.0, 0.0, False)
        print('kite identify: interrupted: zero volts sent', file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _sim_release(node) -> bool:
    import rclpy

    from kite_interfaces.srv import SimFault
    client = node.create_client(SimFault, '/sim/inject_fault')
    if not client.wait_for_service(timeout_sec=10.0):
        print('kite identify: no /sim/inject_fault service (is the simulator running?)', file=sys.stderr)
        return False
    future = client.call_async(SimFault.Request(fault=SimFault.Request.FAULT_CABLE_BREAK, active=True))
    rclpy.spin_until_future_complete(node, future, timeout_sec=10.0)
    ok = future.done() and future.result() is not None and future.result().success
    print(f'kite identify: tether parted in the simulator: {future.result().message if future.done() else "no answer"}')
    return bool(ok)
