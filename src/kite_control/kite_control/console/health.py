"""Health of the nodes the operator depends on, and the alarms that follow from it (plain Python).

A node is "up" when it is in the ROS graph (in a replay, when its recorded diagnostics or data are
fresh); a node that is not up is greyed out, and one that was up and went away raises an alarm.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional


@dataclass(frozen=True)
class Component:
    key: str
    label: str
    node: str              # node name as in the graph and in /diagnostics status names
    topic: str = ''        # the data this node must keep sending while up ('' : none)
    critical: bool = True  # losing it is an error (else a warning)


COMPONENTS = (
    Component('driver', 'Winch driver', 'winch_driver'),
    Component('estimator', 'Estimator', 'estimator', '/winch/state'),
    Component('controller', 'Controller', 'controller', '/controller/status'),
    Component('link', 'Autopilot link', 'mavlink_bridge', '/glider/state'),
    Component('recorder', 'Recorder', 'recorder', '', critical=False),
)


class HealthBook:
    def __init__(self, components: Iterable[Component] = COMPONENTS, diag_stale_s: float = 3.0,
                 data_stale_s: float = 1.0, battery_low_v: float = 21.0):
        self.components = list(components)
        self.diag_stale_s = diag_stale_s
        self.data_stale_s = data_stale_s
        self.battery_low_v = battery_low_v
        self.graph: set = set()
        self.diag: Dict[str, dict] = {}
        self.diag_t: Dict[str, float] = {}
        self.topic_t: Dict[str, float] = {}
        self.link: Optional[dict] = None
        self.seen: set = set()

    def note_diag(self, entry: dict, now_s: float) -> None:
        name = entry['name'].rsplit('/', 1)[-1]
        self.diag[name] = entry
        self.diag_t[name] = now_s

    def note_topic(self, topic: str, now_s: float) -> None:
        self.topic_t[topic] = now_s

    def set_graph(self, node_names: Iterable[str]) -> None:
        self.graph = set(node_names)

    def age(self, topic: str, now_s: float) -> Optional[float]:
        t = self.topic_t.get(topic)
        return None if t is None else max(0.0, now_s - t)

    def _up(self, c: Component, now_s: float, replay: bool) -> bool:
        if not replay:
            return c.node in self.graph
        fresh_diag = now_s - self.diag_t.get(c.node, -1e9) < self.diag_stale_s
        data_age = self.age(c.topic, now_s) if c.topic else None
        return fresh_diag or (data_age is not None and data_age < self.data_stale_s)

    def report(self, now_s: float, replay: bool = False, winch: Optional[dict] = None,
               controller: Optional[dict] = None) -> Dict[str, object]:
        comps: List[dict] = []
        alarms: List[dict] = []

        def alarm(level: str, source: str, text: str) -> None:
            alarms.append({'level': level, 'source': source, 'text': text})

        for c in self.components:
            up = self._up(c, now_s, replay)
            diag = self.diag.get(c.node)
            diag_age = None if c.node not in self.diag_t else round(now_s - self.diag_t[c.node], 2)
            data_age = self.age(c.topic, now_s) if c.topic else None
            entry = {'key': c.key, 'label': c.label, 'node': c.node, 'up': up, 'level': 'down',
                     'message': 'not running', 'diag_age_s': diag_age,
                     'data_age_s': None if data_age is None else round(data_age, 2),
                     'values': diag['values'] if diag else {}}
            if up:
                self.seen.add(c.key)
                if diag is None or diag_age is None or diag_age > self.diag_stale_s:
                    entry['level'], entry['message'] = 'stale', 'no diagnostics'
                    alarm('warn', c.label, f'no diagnostics from {c.node} for {self.diag_stale_s:g} s')
                else:
                    entry['level'], entry['message'] = diag['level'], diag['message']
                    if diag['level'] == 'error':
                        alarm('error', c.label, diag['message'] or 'error')
                    elif diag['level'] == 'warn':
                        alarm('warn', c.label, diag['message'] or 'warning')
                if c.topic and (data_age is None or data_age > self.data_stale_s):
                    what = 'never received' if data_age is None else f'{data_age:.1f} s old'
                    alarm('error' if c.critical else 'warn', c.label, f'{c.topic} {what}')
                    if entry['level'] == 'ok':
                        entry['level'] = 'warn'
            elif c.key in self.seen:
                entry['message'] = 'lost'
                alarm('error' if c.critical else 'warn', c.label, f'{c.node} is no longer running')
            comps.append(entry)

        link = self.link
        bridge_up = any(e['up'] for e in comps if e['key'] == 'link')
        if link is not None and bridge_up and not link.get('connected'):
            age = link.get('heartbeat_age_s')
            alarm('error', 'Autopilot link', 'no autopilot heartbeat' + (f' for {age:.1f} s' if age else ''))
        if controller:
            said = any(a['source'] == 'Controller' and a['level'] == 'error' for a in alarms)
            if controller.get('mode_name') == 'FAULT' and not said:   # its diagnostics may say it already
                reason = controller.get('reason') or 'see controller'
                alarm('error', 'Controller', reason if reason.startswith('FAULT') else 'FAULT: ' + reason)
            for text in controller.get('limits', []):
                alarm('warn', 'Controller', text)
        if winch and winch.get('battery_voltage_v') is not None and winch['battery_voltage_v'] < self.battery_low_v:
            alarm('warn', 'Battery', f"battery {winch['battery_voltage_v']:.1f} V below {self.battery_low_v:g} V")
        unique = list({(a['level'], a['source'], a['text']): a for a in alarms}.values())
        unique.sort(key=lambda a: 0 if a['level'] == 'error' else 1)
        return {'components': comps, 'alarms': unique}


def recorder_summary(values: Dict[str, str], message: str = '') -> Dict[str, object]:
    """Bag name and size out of whatever keys the recorder's /diagnostics uses (the recorder of this
    repository: 'bag' folder, 'file', 'size_mb', 'messages'; message 'recording N topics into ...')."""
    def pick(*words):
        for k, v in values.items():
            if any(w in k.lower() for w in words):
                return k, v
        return None, None
    _, bag = pick('bag', 'path', 'uri', 'file')
    size_key, size = pick('size', 'bytes')
    if size is not None and size_key.lower().endswith('_mb'):
        size = f'{size} MB'
    elif size is not None and size_key.lower().endswith('bytes'):
        size = f'{size} B'
    state_key, state = pick('recording', 'active')
    recording = (str(state).lower() in ('true', '1', 'yes', 'on', 'recording')) if state_key else \
        message.lower().startswith('recording')
    return {'bag': bag, 'size': size, 'recording': recording}
