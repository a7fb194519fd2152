"""Compare a recorded /winch/state stream with one recomputed from the same bag's /winch/sensors
(plain Python, no ROS): the replay acceptance "reproduces the recorded /winch/state exactly".

Messages are compared as their CDR bytes, so "equal" means bit for bit, every field including the
header (the estimator copies the sensor message's stamp, a field of the message, not a receive time).
They are paired by that stamp: bytes 4..12 of the CDR (after the 4-byte encapsulation header come
the header's int32 sec and uint32 nanosec).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Dict, Iterable, List, Optional

from kite_control.bag.mcap_reader import open_bag


def stamp_key(cdr: bytes) -> bytes:
    return bytes(cdr[4:12])


def stamp_s(key: bytes) -> float:
    return int.from_bytes(key[:4], 'little', signed=True) + int.from_bytes(key[4:8], 'little') * 1e-9


@dataclass
class StateComparison:
    sensors: int = 0                 # /winch/sensors in the recorded bag
    recorded_states: int = 0         # /winch/state in the recorded bag
    recorded_states_unpaired: int = 0  # recorded states whose stamp is no recorded sensor message's
    sensors_without_state: int = 0   # recorded sensor messages the live estimator answered not at all
    replayed_states: int = 0
    paired: int = 0                  # recorded states with a replayed state of the same stamp
    identical: int = 0               # of those, equal byte for byte
    first_difference_s: Optional[float] = None
    missing_in_replay: int = 0
    notes: List[str] = field(default_factory=list)

    @property
    def exact(self) -> bool:
        return self.recorded_states > 0 and self.identical == self.recorded_states == self.replayed_states

    def as_dict(self) -> dict:
        return dict(asdict(self), exact=self.exact)


def _by_stamp(datas: Iterable[bytes], what: str, notes: List[str]) -> Dict[bytes, bytes]:
    out: Dict[bytes, bytes] = {}
    for d in datas:
        k = stamp_key(d)
        if k in out and out[k] != d:
            notes.append(f'{what}: two different messages with stamp {stamp_s(k):.9f}')
        out[k] = d
    return out


def compare_states(recorded_bag: str, replayed_bag: str, state_topic: str = '/winch/state',
                   sensor_topic: str = '/winch/sensors') -> StateComparison:
    c = StateComparison()
    rec = open_bag(recorded_bag)
    sensors, states = [], []
    for m in rec.messages([sensor_topic, state_topic]):
        (sensors if m.topic == sensor_topic else states).append(bytes(m.data))
    rep = [bytes(m.data) for m in open_bag(replayed_bag).messages([state_topic])]
    c.sensors, c.recorded_states, c.replayed_states = len(sensors), len(states), len(rep)
    sensor_keys = {stamp_key(d) for d in sensors}
    rec_by = _by_stamp(states, 'recorded', c.notes)
    rep_by = _by_stamp(rep, 'replayed', c.notes)
    c.recorded_states_unpaired = sum(1 for k in rec_by if k not in sensor_keys)
    c.sensors_without_state = sum(1 for k in sensor_keys if k not in rec_by)
    for d in states:  # in recorded order, so the first difference is the earliest
        k = stamp_key(d)
        other = rep_by.get(k)
        if other is None:
            c.missing_in_replay += 1
            continue
        c.paired += 1
        if other == d:
            c.identical += 1
        elif c.first_difference_s is None:
            c.first_difference_s = stamp_s(k)
    return c
