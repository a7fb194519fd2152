"""Read rosbag2 MCAP bags: a single .mcap file or a bag folder (metadata.yaml and rotated files).

Records are read in file order with chunk CRCs checked, so a file cut short by a crash (no
summary, a partial last record) yields every message up to the last whole chunk and reports
`truncated`. Missing, empty and foreign files raise BagError saying which and why.
"""
from __future__ import annotations

import os
import re
import struct
from typing import Dict, Iterable, Iterator, List, Optional

from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader

from kite_common.yamlfile import ConfigError, safe_load_text
from kite_control.bag.durable import inside
from kite_control.bag.storage import EXTENSION, BagError, BagMessage, TopicInfo

MAGIC = b'\x89MCAP0\r\n'
try:
    from zstandard import ZstdError
except ImportError:  # no zstd: chunks compressed with it are refused by the mcap library instead
    ZstdError = McapError
# What a cut-off or damaged file raises inside the mcap library (lz4 raises RuntimeError).
_READ_ERRORS = (McapError, ZstdError, struct.error, ValueError, RuntimeError, EOFError, KeyError)
# A record cut off by the end of the file raises one of these; anything else is a record with bad content.
_END_ERRORS = (EndOfFile, EOFError, struct.error)
_DAMAGE_ERRORS = (CRCValidationError, ZstdError)  # a whole chunk whose bytes are wrong


def _reason(exc: BaseException, size: int, where: int) -> str:
    """Say what went wrong even when the exception's own text is empty (EndOfFile(), struct.error)."""
    text = str(exc)
    if isinstance(exc, _END_ERRORS) or not text:
        return f'{type(exc).__name__}: the file ends inside a record ({size} bytes in all, read up to {where})'
    return f'{type(exc).__name__}: {text}'


def _check_file(path: str) -> None:
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file or folder')
    if os.path.isdir(path):
        raise BagError(f'{path}: is a folder, not an MCAP file')
    size = os.path.getsize(path)
    if size == 0:
        raise BagError(f'{path}: file is empty (0 bytes): nothing was recorded')
    with open(path, 'rb') as f:
        head = f.read(len(MAGIC))
    if head != MAGIC:
        raise BagError(f'{path}: not an MCAP file (starts with {head[:8]!r}, expected the MCAP magic)')


class McapFileReader:
    """One MCAP file of a ros2 bag."""

    def __init__(self, path: str):
        _check_file(path)
        self.path = path
        self.truncated = False
        self.problems: List[str] = []
        self.metadata: Dict[str, Dict[str, str]] = {}
        self._topics: Optional[List[TopicInfo]] = None
        self._check_profile()

    def _check_profile(self) -> None:
        with open(self.path, 'rb') as f:
            size = os.path.getsize(self.path)
            try:
                header = next(iter(StreamReader(f, record_size_limit=1 << 20).records))
            except StopIteration:
                raise BagError(f'{self.path}: MCAP header unreadable: no record after the magic '
                               f'({size} bytes in all)') from None
            except _READ_ERRORS as exc:
                raise BagError(f'{self.path}: MCAP header unreadable: {_reason(exc, size, f.tell())}') from None
        if not isinstance(header, Header):
            raise BagError(f'{self.path}: MCAP file does not start with a header record')
        if header.profile != 'ros2':
            raise BagError(f"{self.path}: MCAP profile is '{header.profile}', not 'ros2': not a ROS 2 bag")
        self.library = header.library

    def _records(self) -> Iterator[object]:
        """Every readable record in file order; stops at the first unreadable byte and says why."""
        self.truncated, self.problems, footer_seen = False, [], False
        size = os.path.getsize(self.path)
        with open(self.path, 'rb') as f:
            reader = StreamReader(f, validate_crcs=True)
            start = f.tell()  # where the record being read starts (a chunk's records come out after all of it)
            try:
                for record in reader.records:
                    if isinstance(record, Footer):
                        footer_seen = True
                    yield record
                    start = f.tell()
            except _READ_ERRORS as exc:
                where = f.tell()
                if not isinstance(exc, _END_ERRORS):
                    # a whole record whose content is wrong: bad disk, copy or edit, not a crash
                    what = (f'is damaged: the chunk (record) at byte {start} is corrupt'
                            if isinstance(exc, _DAMAGE_ERRORS) else f'is damaged at byte {start}')
                    self.problems.append(f'{self.path}: {what} ({size} bytes in all): {_reason(exc, size, where)}; '
                                         'read what came before it')
                    self.truncated = not footer_seen
                    return
                self.truncated = not footer_seen
                what = 'ends early (no summary: recorder killed?)' if self.truncated else 'is damaged'
                self.problems.append(f'{self.path}: {what} near byte {where} of {size}: '
                                     f'{_reason(exc, size, where)}; read what came before')

    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
        wanted = set(topics) if topics else None
        schemas: Dict[int, Schema] = {}
        channels: Dict[int, Channel] = {}
        skipped: set = set()
        for record in self._records():
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                schema = schemas.get(record.schema_id)
                reason = self._unusable(record, schema)
                if reason:
                    if record.id not in skipped:
                        self.problems.append(f"{self.path}: channel '{record.topic}' skipped: {reason}")
                    skipped.add(record.id)
                    continue
                channels[record.id] = record
            elif isinstance(record, Message):
                ch = channels.get(record.channel_id)
                if ch is None or (wanted is not None and ch.topic not in wanted):
                    continue
                yield BagMessage(ch.topic, schemas[ch.schema_id].name, record.data, record.log_time,
                                 record.publish_time, record.sequence)
            elif isinstance(record, Metadata):
                self.metadata[record.name] = dict(record.metadata)

    @staticmethod
    def _unusable(channel: Channel, schema: Optional[Schema]) -> str:
        if schema is None:
            return f'no schema {channel.schema_id}'
        if schema.encoding != 'ros2msg':
            return f"schema encoding '{schema.encoding}', expected 'ros2msg'"
        if channel.message_encoding != 'cdr':
            return f"message encoding '{channel.message_encoding}', expected 'cdr'"
        return ''

    def topics(self) -> List[TopicInfo]:
        if self._topics is None:
            counts: Dict[str, int] = {}
            info: Dict[str, TopicInfo] = {}
            schemas: Dict[int, Schema] = {}
            channel_topic: Dict[int, str] = {}
            for record in self._records():
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.schema_id in schemas and record.topic not in info:
                    info[record.topic] = TopicInfo(record.topic, schemas[record.schema_id].name,
                                                   record.message_encoding,
                                                   record.metadata.get('offered_qos_profiles', ''))
                    counts.setdefault(record.topic, 0)
                    channel_topic[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = channel_topic.get(record.channel_id)
                    if topic:
                        counts[topic] += 1
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
            self._topics = [TopicInfo(t.name, t.type, t.serialization_format, t.offered_qos_profiles,
                                      counts[t.name]) for t in info.values()]
        return self._topics

    def schemas(self) -> Dict[str, str]:
        """type name -> ros2msg text, as stored in this file."""
        return {r.name: r.data.decode() for r in self._records() if isinstance(r, Schema)}


def _listed_files(folder: str) -> List[str]:
    """relative_file_paths of the folder's metadata.yaml ([] when it is missing or unreadable)."""
    meta = os.path.join(folder, 'metadata.yaml')
    if not os.path.exists(meta):
        return []
    try:
        with open(meta, encoding='utf-8') as f:
            info = (safe_load_text(f.read(), meta) or {}).get('rosbag2_bagfile_information', {})
        return [str(p) for p in info.get('relative_file_paths', []) or []]
    except (ConfigError, AttributeError, OSError, UnicodeDecodeError, TypeError):
        return []


def _index(name: str) -> int:
    m = re.search(r'_(\d+)\.mcap$', name)
    return int(m.group(1)) if m else 0


class BagReader:
    """A bag: a folder of rotated MCAP files (in order) or one MCAP file.

    Only files inside the folder are read: a metadata.yaml entry that points elsewhere ('../x.mcap',
    an absolute path, a link out of the folder) is left out and named in `refused` and `problems`."""

    def __init__(self, path: str):
        if not os.path.exists(path):
            raise BagError(f'{path}: no such file or folder')
        self.path = path
        self.refused: List[str] = []
        if os.path.isdir(path):
            names = self._folder_files(path)
            self.files = [McapFileReader(os.path.join(path, n)) for n in names]
        else:
            self.files = [McapFileReader(path)]

    def _folder_files(self, path: str) -> List[str]:
        names: List[str] = []
        for p in _listed_files(path):
            if not inside(path, p):
                self.refused.append(p)
            elif os.path.exists(os.path.join(path, p)):
                names.append(p)
        # files metadata.yaml does not list yet (the recorder died before finishing them) come after
        extra = sorted((n for n in os.listdir(path) if n.endswith(EXTENSION) and n not in names), key=_index)
        self.refused += [n for n in extra if not inside(path, n)]  # a link to a file elsewhere
        names += [n for n in extra if inside(path, n)]
        if not names:
            raise BagError(f'{path}: bag folder holds no {EXTENSION} files')
        return names

    @property
    def truncated(self) -> bool:
        return any(f.truncated for f in self.files)

    @property
    def problems(self) -> List[str]:
        refused = [f"{os.path.join(self.path, 'metadata.yaml')}: lists '{p}', outside the bag folder: not read"
                   for p in self.refused]
        return refused + [p for f in self.files for p in f.problems]

    def topics(self) -> List[TopicInfo]:
        merged: Dict[str, TopicInfo] = {}
        for f in self.files:
            for t in f.topics():
                old = merged.get(t.name)
                count = t.message_count + (old.message_count if old else 0)
                merged[t.name] = TopicInfo(t.name, t.type, t.serialization_format, t.offered_qos_profiles, count)
        return list(merged.values())

    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
        topics = list(topics) if topics else None
        for f in self.files:
            yield from f.messages(topics)


def open_bag(path: str) -> BagReader:
    return BagReader(path)
