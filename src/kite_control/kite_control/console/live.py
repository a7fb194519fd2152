"""What the page is shown: the latest data, diagnostics and commands, and the frames built from them
(plain Python). The subscription callbacks and the server thread meet here, under one lock.
"""
from __future__ import annotations

import threading
import time
from typing import Dict, List, Optional

from kite_control.console.health import HealthBook, recorder_summary
from kite_control.console.setpoints import SetpointRelay

STREAMS = ('/winch/state', '/glider/state', '/controller/status')
RECENT_COMMANDS = 20


class LiveState:
    def __init__(self, health: HealthBook):
        self.lock = threading.Lock()
        self.health = health
        self.winch: Optional[dict] = None
        self.glider: Optional[dict] = None
        self.controller: Optional[dict] = None
        self.winch_seq = self.glider_seq = 0
        self.recorder_values: Dict[str, str] = {}
        self.recorder_diag: Optional[dict] = None
        self.recent: List[dict] = []

    # --- from the subscriptions (frames.* of each message) ------------------------------------------
    def note_winch(self, frame: dict, now_s: float) -> None:
        with self.lock:
            self.winch, self.winch_seq = frame, self.winch_seq + 1
            self.health.note_topic('/winch/state', now_s)

    def note_glider(self, frame: dict, now_s: float) -> None:
        with self.lock:
            self.glider, self.glider_seq = frame, self.glider_seq + 1
            self.health.note_topic('/glider/state', now_s)

    def note_controller(self, frame: dict, now_s: float) -> None:
        with self.lock:
            self.controller = frame
            self.health.note_topic('/controller/status', now_s)

    def note_link(self, frame: dict) -> None:
        with self.lock:
            self.health.link = frame

    def note_diag(self, entries: List[dict], now_s: float) -> None:
        with self.lock:
            for e in entries:
                self.health.note_diag(e, now_s)
                if e['name'].rsplit('/', 1)[-1] == 'recorder':
                    self.recorder_values, self.recorder_diag = e['values'], e

    def set_graph(self, node_names) -> None:
        with self.lock:
            self.health.set_graph(node_names)

    def note_command(self, entry: dict) -> None:
        with self.lock:
            self.recent = (self.recent + [entry])[-RECENT_COMMANDS:]

    # --- to the page (from the server thread) ---------------------------------------------------------
    def hello(self, node: str, setpoints: SetpointRelay, flags: dict) -> dict:
        with self.lock:
            return {'type': 'hello', 'node': node, 'controller_node': setpoints.node_name,
                    'params': setpoints.to_json(), 'params_version': setpoints.version,
                    'recent': list(self.recent), **flags}

    def frame(self, now_s: float, setpoints: SetpointRelay, flags: dict, record_service: bool) -> dict:
        replay = flags['replay']
        with self.lock:
            f = {'type': 'frame', 't': time.time(), 'winch': self.winch, 'winch_seq': self.winch_seq,
                 'glider': self.glider, 'glider_seq': self.glider_seq, 'controller': self.controller,
                 'link': self.health.link, 'recorder': self._recorder(replay, record_service),
                 'health': self.health.report(now_s, replay, self.winch, self.controller),
                 'ages': {t: (None if a is None else round(a, 2)) for t in STREAMS
                          for a in [self.health.age(t, now_s)]},
                 'params_version': setpoints.version, **flags}
            params = setpoints.due(now_s)
            if params is not None:
                f['params'] = params
            return f

    def _recorder(self, replay: bool, record_service: bool) -> dict:
        d = self.recorder_diag or {}
        return {**recorder_summary(self.recorder_values, d.get('message', '')), 'level': d.get('level'),
                'message': d.get('message', ''), 'up': 'recorder' in self.health.graph or (replay and bool(d)),
                'service': record_service}
