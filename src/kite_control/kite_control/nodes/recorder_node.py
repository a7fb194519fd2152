"""The recorder: every topic (or a list) through raw subscriptions into a rosbag2-compatible MCAP bag.

New topics are picked up while running (graph polled every discovery_period_s). SIGINT/SIGTERM
finish the bag (summary, metadata.yaml); a SIGKILL loses at most about flush_period_s of data, a
power cut at most fsync_period_s: the file is fsynced on that period, and at once on a controller
mode or phase change, a controller safety flag or an ERROR on /diagnostics (bag/sync_triggers.py).
The bag's folder, file, size and message count are on /diagnostics.

/recorder/record (std_srvs/SetBool) is the console's Record/Stop: false finishes the current bag
(summary, metadata.yaml; the subscriptions stay), true starts a new bag folder. Whether it is recording
is the `recording` value on /diagnostics.
"""
from __future__ import annotations

import os
import time
from typing import Dict

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import SetBool

from kite_common.diagnostics import ERROR, OK, WARN, Diagnostics
from kite_common.drain import drain
from kite_common.main import run_node
from kite_common.node_params import ParamTable
from kite_common.paced_executor import PacedExecutor
from kite_common.params import ParamSpec
from kite_control.bag.durable import BagExists
from kite_control.bag.mcap_writer import BagWriter, qos_profile_dict, qos_yaml
from kite_control.bag.msgdefs import cached_definition
from kite_control.bag.qos import adapted_subscription, topic_list
from kite_control.bag.storage import BagError, TopicInfo
from kite_control.bag.sync_triggers import SyncTriggers
from kite_control.bag.types import message_class
from kite_interfaces.msg import ControllerStatus

PARAMS = [
    ParamSpec('output_dir', 'bags', 'folder in which each recording gets its own bag folder'),
    ParamSpec('bag_name', '', "bag folder name ('' = kite_YYYYmmdd-HHMMSS)"),
    ParamSpec('topics', '', "topics to record, separated by spaces or commas ('' = all topics)"),
    ParamSpec('max_bag_size_mb', 0.0, 'start a new file at this size, MB (0: never)', 0.0, 1e6),
    ParamSpec('max_bag_duration_s', 0.0, 'start a new file after this long, s (0: never)', 0.0, 1e6),
    ParamSpec('flush_period_s', 0.5, 'write the open chunk at least this often: the most a crash loses, s',
              0.05, 1.0),
    ParamSpec('fsync_period_s', 2.0, 'fsync the file at least this often: the most a power cut loses, s '
              '(at once too on a mode or phase change, a safety flag or an ERROR on /diagnostics)', 0.2, 30.0),
    ParamSpec('discovery_period_s', 0.5, 'how often the graph is checked for new topics, s', 0.1, 10.0),
    ParamSpec('queue_depth', 1000, 'subscription queue depth per topic', 10, 100000),
    # a wake-up costs far more than a message and each one drains every queue: 10 ms puts ~13 messages of a
    # 1.25 kHz topic in each (queue_depth is the bound) and adds 10 ms to what a SIGKILL can lose
    ParamSpec('wake_pause_s', 0.01, 'pause before each wait for messages, s (0: wake for every message)',
              0.0, 0.1),
    ParamSpec('record_on_start', True, 'start recording at once (false: wait for /recorder/record true)'),
    ParamSpec('nice', -10, 'niceness of all recorder threads: a busy machine must not starve the recording '
              '(below 0 needs CAP_SYS_NICE; refused: normal scheduling, logged)', -20, 19),
]


_RENICED: set = set()


def _renice(nice: int) -> str:
    """Linux niceness is per thread: set it for every thread not done yet (DDS starts threads of its
    own, some after the node is up, so this runs again at each discovery round)."""
    try:
        tids = {int(t) for t in os.listdir('/proc/self/task')} - _RENICED
    except OSError:
        tids = {0}
    try:
        for tid in tids:
            os.setpriority(os.PRIO_PROCESS, tid, nice)
            _RENICED.add(tid)
    except OSError as exc:
        return f'nice {nice} refused ({exc.strerror}): normal scheduling'
    return f'nice {nice}'

_REL = {'reliable': ReliabilityPolicy.RELIABLE, 'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DUR = {'transient_local': DurabilityPolicy.TRANSIENT_LOCAL, 'volatile': DurabilityPolicy.VOLATILE}


def _offered(info) -> dict:
    q = info.qos_profile
    return qos_profile_dict(history=q.history.name.lower(), depth=q.depth, reliability=q.reliability.name.lower(),
                            durability=q.durability.name.lower(), liveliness=q.liveliness.name.lower())


class _Tap:
    """Subscription callback of one topic. The executor hands over one message per wake-up; under
    load that is slower than the sensor rate, so each call also drains what else is queued."""

    MAX_DRAIN = 200

    def __init__(self, recorder: 'Recorder', topic: str):
        self.recorder, self.topic, self.sub = recorder, topic, None

    def __call__(self, data: bytes, info) -> None:
        self.recorder._on_message(self.topic, data, info)
        for queued, queued_info in drain(self.sub, raw=True, limit=self.MAX_DRAIN):
            self.recorder._on_message(self.topic, queued, queued_info)


class Recorder(Node):
    def __init__(self):
        super().__init__('recorder')
        self.params = ParamTable(self, PARAMS)
        p = self.params
        self.wanted = topic_list(p['topics'])
        self.subs: Dict[str, object] = {}
        self.topic_infos: Dict[str, tuple] = {}  # topic -> (TopicInfo, msgdef): a new bag gets them all
        self.skipped: Dict[str, str] = {}
        self.error = ''
        self.bag = None
        self.recording = False
        self.bags_made = 0
        self.folder = ''
        self.last_finished = ''
        self.scheduling = _renice(p['nice'])
        self.diagnostics = Diagnostics(self, self._report)
        self.create_service(SetBool, '~/record', self._on_record)
        if p['record_on_start']:
            self._start_bag()
        self.get_logger().info(f'{"recording" if self.recording else "not recording"} '
                               f'{"all topics" if not self.wanted else ", ".join(self.wanted)}'
                               f'{" into " + self.folder if self.recording else ""} ({self.scheduling})')
        # subscribed even while not recording (or after a failure): /recorder/record true starts at once
        self.create_timer(p['discovery_period_s'], self._discover)
        self.create_timer(min(0.25, p['flush_period_s'] / 2), self._tick)
        # fsync on its own grid (a late tick does not stretch the period) and at once on the moments that matter
        self.triggers, self.syncs, self.last_sync_reason = SyncTriggers(), 0, ''
        self.create_timer(p['fsync_period_s'], lambda: self._sync(''))
        self.create_subscription(ControllerStatus, '/controller/status', self._on_status, 10)
        self.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics, 50)
        self._discover()

    @property
    def wake_pause_s(self) -> float:
        """PacedExecutor's pause."""
        return self.params['wake_pause_s']

    def _new_folder(self) -> str:
        p = self.params
        name = p['bag_name'] or time.strftime('kite_%Y%m%d-%H%M%S')
        if self.bags_made:  # the second bag of this run: never into the first one's folder
            name = f'{name}_{self.bags_made + 1}' if p['bag_name'] else name
        folder = os.path.abspath(os.path.join(p['output_dir'], name))
        k = 2
        while os.path.exists(folder) and os.listdir(folder):
            folder = os.path.abspath(os.path.join(p['output_dir'], f'{name}_{k}'))
            k += 1
        return folder

    def _start_bag(self) -> bool:
        p = self.params
        self.bag, self.error = None, ''
        for _ in range(100):  # another recorder may take the same name in the same second: the next one
            self.folder = self._new_folder()
            try:
                self.bag = BagWriter(self.folder, p['max_bag_size_mb'], p['max_bag_duration_s'],
                                     flush_period_s=p['flush_period_s'], fsync_period_s=p['fsync_period_s'])
                break
            except BagExists as exc:
                self.error = str(exc)
            except BagError as exc:
                self.error = str(exc)
                break
        if self.bag is None:
            self.get_logger().error(f'cannot record: {self.error}')
            self.recording = False
            return False
        for info, msgdef in self.topic_infos.values():
            self.bag.create_topic(info, msgdef)
        self.bags_made += 1
        self.recording, self.error = True, ''
        return True

    def _finish_bag(self):
        """-> (ok, what happened)"""
        bag, self.bag, self.recording = self.bag, None, False
        if bag is None:
            return True, 'not recording'
        count = bag.message_count
        try:
            bag.close()
        except (OSError, BagError) as exc:
            self.error = f'finishing {self.folder} failed: {exc}'
            self.get_logger().error(self.error)
            return False, self.error
        self.last_finished = self.folder
        text = f'bag finished: {self.folder} ({count} messages)'
        print(f'recorder: {text}', flush=True)
        return True, text

    def _on_record(self, request, response):
        if request.data:
            if self.recording:
                response.success, response.message = True, f'already recording into {self.folder}'
            else:
                response.success = self._start_bag()
                response.message = f'recording into {self.folder}' if response.success else self.error
        else:
            response.success, response.message = self._finish_bag()
        self.get_logger().info(f'/recorder/record {request.data}: {response.message}')
        self.diagnostics.publish_now()
        return response

    def _discover(self) -> None:
        if not self.scheduling.endswith('normal scheduling'):
            self.scheduling = _renice(self.params['nice'])
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.skipped or (self.wanted and topic not in self.wanted):
                continue
            if len(types) != 1:
                self._skip(topic, f'published with several types {types}')
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: come back when someone publishes
            try:
                cls = message_class(types[0])
                msgdef = cached_definition(types[0])
            except BagError as exc:
                self._skip(topic, str(exc))
                continue
            offered = [_offered(i) for i in publishers]
            sub_qos = adapted_subscription(offered)
            info = TopicInfo(topic, types[0], 'cdr', qos_yaml(offered))
            self.topic_infos[topic] = (info, msgdef)
            if self.bag is not None:
                self.bag.create_topic(info, msgdef)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.params['queue_depth'],
                             reliability=_REL[sub_qos['reliability']], durability=_DUR[sub_qos['durability']])
            tap = _Tap(self, topic)
            self.subs[topic] = tap.sub = self.create_subscription(cls, topic, tap, qos, raw=True)
            self.get_logger().info(f'recording {topic} ({types[0]})')

    def _skip(self, topic: str, why: str) -> None:
        self.skipped[topic] = why
        self.get_logger().warning(f'not recording {topic}: {why}')

    def _on_message(self, topic: str, data: bytes, info) -> None:
        if self.bag is None:
            return
        received = info.get('received_timestamp') or time.time_ns()
        try:
            self.bag.write(topic, data, received, info.get('source_timestamp') or received)
        except (OSError, BagError) as exc:  # disk full, folder gone: say so, keep the node up
            self._fail(exc)

    def _with_bag(self, action) -> bool:
        """action(bag) while recording; a disk or folder error ends the bag and is reported. True: done."""
        if self.bag is None:
            return False
        try:
            action(self.bag)
        except (OSError, BagError) as exc:
            self._fail(exc)
            return False
        return True

    def _tick(self) -> None:
        self._with_bag(BagWriter.tick)

    def _sync(self, reason: str) -> None:
        """fsync now: on the period ('') or because of an event (the reason is logged)."""
        if not self._with_bag(BagWriter.sync):
            return
        self.syncs += 1
        if reason:
            self.last_sync_reason = reason
            self.get_logger().info(f'bag fsynced: {reason}')

    def _on_status(self, msg: ControllerStatus) -> None:
        reason = self.triggers.controller(msg.mode, msg.phase, msg.limit_flags)
        if reason:
            self._sync(reason)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        reason = self.triggers.diagnostics((s.name, s.level[0] if isinstance(s.level, bytes) else s.level)
                                           for s in msg.status)
        if reason:
            self._sync(reason)

    def _fail(self, exc: Exception) -> None:
        self.error = f'writing {self.folder} failed: {exc}'
        self.get_logger().error(self.error)
        self.bag, self.recording = None, False
        self.diagnostics.publish_now()

    def _report(self):
        if self.bag is None:
            values = {'recording': 'false', 'bag': self.folder, 'last_finished': self.last_finished,
                      'topics': len(self.subs), 'scheduling': self.scheduling}
            if self.error:
                return ERROR, self.error, values
            return OK, 'not recording (start with /recorder/record true)', values
        values = {'recording': 'true', 'bag': self.folder, 'file': os.path.basename(self.bag.current.path),
                  'size_mb': f'{self.bag.size_bytes / 1e6:.3f}', 'messages': self.bag.message_count,
                  'files': len(self.bag.finished_files) + 1, 'topics': len(self.subs), 'scheduling': self.scheduling,
                  'fsyncs': self.syncs, 'last_fsync_reason': self.last_sync_reason}
        if self.skipped:
            values['skipped'] = '; '.join(f'{t}: {w}' for t, w in self.skipped.items())
            return WARN, f'recording {len(self.subs)} topics, {len(self.skipped)} skipped', values
        return OK, f'recording {len(self.subs)} topics into {os.path.basename(self.folder)}', values

    def before_exit(self) -> None:
        self._take_queued()
        self._finish_bag()

    def _take_queued(self) -> None:
        """At a stop, what the subscriptions hold already goes into the bag too (in arrival order), so
        the last messages of the other nodes, stopped just before, are not left in the queues."""
        queued = []
        for topic, sub in self.subs.items():
            try:
                queued += [(info.get('received_timestamp') or 0, topic, data, info)
                           for data, info in drain(sub, raw=True, limit=100_000)]
            except Exception as exc:  # noqa: BLE001 - a context already shut down: keep what was written
                self.get_logger().warning(f'{topic}: queued messages not taken at the stop: {exc}')
        for _t, topic, data, info in sorted(queued, key=lambda q: q[0]):
            self._on_message(topic, data, info)


def main(args=None) -> int:
    return run_node(Recorder, args, executor=PacedExecutor)


if __name__ == '__main__':
    raise SystemExit(main())
