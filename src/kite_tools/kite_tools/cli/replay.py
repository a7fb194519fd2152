"""`kite replay BAG [--rate R] [--topics ...] [--start-offset S] [--loop] [--clock]`: publish a bag again.

The serialized messages go out unchanged, on their recorded topics and types, with the recorded
spacing divided by R (0: as fast as possible), from S seconds after the first of them; --clock also
publishes the bag's time on /clock (start the nodes with use_sim_time:=true). A truncated bag plays
what is readable.
"""
from __future__ import annotations

import signal
import sys
import time

from kite_control.bag.mcap_reader import open_bag
from kite_control.bag.qos import parse_offered
from kite_control.bag.replay import Player
from kite_control.bag.storage import BagError
from kite_control.bag.types import message_class


def add_replay_arguments(parser) -> None:
    parser.add_argument('bag', help='bag folder or .mcap file')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor R (0: as fast as possible)')
    parser.add_argument('--topics', nargs='+', default=None, help='only these topics')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                        help='skip the first S s of the played topics (from their first message)')
    parser.add_argument('--loop', action='store_true', help='start again at the end')
    parser.add_argument('--clock', action='store_true', help='publish the bag time on /clock')
    parser.add_argument('--wait-for-subscribers', type=float, default=1.0, metavar='S',
                        help='wait up to S s until every topic has a subscriber before starting')


def _qos(offered_text: str):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    offered = parse_offered(offered_text)
    first = offered[0] if offered else {}
    rel = (ReliabilityPolicy.BEST_EFFORT if first.get('reliability') == 'best_effort'
           else ReliabilityPolicy.RELIABLE)
    dur = (DurabilityPolicy.TRANSIENT_LOCAL if first.get('durability') == 'transient_local'
           else DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=max(int(first.get('depth') or 10), 100),
                      reliability=rel, durability=dur)


def _chosen_topics(args):
    """(bag, {topic: info}) to play, or an exit code with the reason printed."""
    try:
        bag = open_bag(args.bag)
        topics = {t.name: t for t in bag.topics()}
    except BagError as exc:
        print(f'kite replay: {exc}', file=sys.stderr)
        return None, 2
    for p in bag.problems:
        print(f'kite replay: warning: {p}', file=sys.stderr)
    if args.topics:
        unknown = [t for t in args.topics if t not in topics]
        if unknown:
            print(f'kite replay: not in the bag: {", ".join(unknown)}; it has: {", ".join(sorted(topics))}',
                  file=sys.stderr)
            return None, 2
        topics = {k: v for k, v in topics.items() if k in args.topics}
    if not any(t.message_count for t in topics.values()):
        print(f'kite replay: {args.bag}: no messages to play', file=sys.stderr)
        return None, 1
    return (bag, topics), 0


def _publishers(node, topics) -> dict:
    publishers = {}
    for name, info in topics.items():
        try:
            publishers[name] = node.create_publisher(message_class(info.type), name, _qos(info.offered_qos_profiles))
        except BagError as exc:
            print(f'kite replay: skipping {name}: {exc}', file=sys.stderr)
    return publishers


def _wait_for_subscribers(publishers: dict, timeout_s: float, stopping: list) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not stopping:
        if all(p.get_subscription_count() > 0 for p in publishers.values()):
            return
        time.sleep(0.02)


def run_replay(args) -> int:
    if args.rate < 0:
        print(f'kite replay: --rate {args.rate} must be >= 0 (0: as fast as possible)', file=sys.stderr)
        return 2
    if not args.start_offset >= 0:
        print(f'kite replay: --start-offset {args.start_offset} must be >= 0 s', file=sys.stderr)
        return 2
    chosen, code = _chosen_topics(args)
    if chosen is None:
        return code
    bag, topics = chosen
    import rclpy
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = Node('kite_replay')
    stopping = []
    signal.signal(signal.SIGINT, lambda *_: stopping.append(1))
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    try:
        publishers = _publishers(node, topics)
        clock = _clock(node) if args.clock else None
        _wait_for_subscribers(publishers, args.wait_for_subscribers, stopping)

        def publish(m):
            pub = publishers.get(m.topic)
            if pub is not None:
                pub.publish(m.data)

        player = Player(publish, args.rate, clock, keep_going=lambda: not stopping, start_offset_s=args.start_offset)
        print(f'kite replay: {args.bag}: {sum(t.message_count for t in topics.values())} messages on '
              f'{len(publishers)} topics at rate {args.rate:g}{" (loop)" if args.loop else ""}', flush=True)
        stats = player.play(lambda: bag.messages(list(publishers)), loop=args.loop)
        print(f'kite replay: published {stats.messages} messages in {stats.wall_s:.2f} s '
              f'(bag span {stats.bag_span_s:.2f} s, {stats.loops} pass(es))', flush=True)
        # give reliable subscribers time to take the last messages before the publishers go away
        end = time.monotonic() + 1.0
        while time.monotonic() < end and not stopping:
            rclpy.spin_once(node, timeout_sec=0.05)
        for p in bag.problems:
            print(f'kite replay: {p}', file=sys.stderr)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _clock(node):
    """/clock at the bag's time, for nodes with use_sim_time."""
    from rosgraph_msgs.msg import Clock
    pub = node.create_publisher(Clock, '/clock', 10)

    def clock(ns: int):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        pub.publish(msg)
    return clock
