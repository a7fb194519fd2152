"""rosbag2-compatible MCAP writing: one file (McapFile) and a rotating bag folder (BagWriter).

The layout follows rosbag2's MCAP storage plugin: header profile 'ros2'; one schema per type,
encoding 'ros2msg', with the full dependency text (msgdefs.py); channels with message encoding
'cdr' and metadata 'offered_qos_profiles'; on close a metadata record 'rosbag2' holding the bag
information as YAML ('serialized_metadata'), then the summary with CRCs. The folder gets the same
information as metadata.yaml, so `ros2 bag play FOLDER`, Foxglove and rosbags read it.

Crash losses stay small: chunks are small and every flush_period_s the open chunk is written and
the stream flushed, so a SIGKILL loses at most the messages of the last period; every
fsync_period_s (and whenever sync() is called: a fault, a phase change, a stop) the file is also
fsynced, so a power cut loses at most the messages of the last fsync period (the file then has no
summary; mcap_reader reads it up to the last whole record, recover.py rewrites it finished). Files
are created exclusively (durable.py), and metadata.yaml is replaced atomically.
"""
from __future__ import annotations

import os
import time
from typing import Callable, Dict, List, Optional

import yaml
from mcap.data_stream import RecordBuilder
from mcap.writer import CompressionType, Writer

from kite_control.bag.durable import BagExists, atomic_write_text, create_exclusive, fsync_dir, fsync_file
from kite_control.bag.msgdefs import cached_definition
from kite_control.bag.storage import EXTENSION, STORAGE_IDENTIFIER, BagError, TopicInfo

LIBRARY = 'kite_control.bag (rosbag2-compatible MCAP)'
ROSBAG2_VERSION = 9
# rosbag2 writes 'infinite' durations as the largest rmw time
INFINITE = {'sec': 9223372036, 'nsec': 854775807}


def qos_profile_dict(history: str = 'keep_last', depth: int = 10, reliability: str = 'reliable',
                     durability: str = 'volatile', liveliness: str = 'automatic') -> dict:
    """One offered QoS profile in rosbag2's (version 9) YAML form."""
    return {'history': history, 'depth': int(depth), 'reliability': reliability, 'durability': durability,
            'deadline': dict(INFINITE), 'lifespan': dict(INFINITE), 'liveliness': liveliness,
            'liveliness_lease_duration': dict(INFINITE), 'avoid_ros_namespace_conventions': False}


def qos_yaml(profiles: List[dict]) -> str:
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False) if profiles else ''


def bag_information(files: List[dict], topics: Dict[str, TopicInfo], counts: Dict[str, int],
                    start_ns: int, end_ns: int) -> dict:
    """The rosbag2_bagfile_information mapping (metadata.yaml and the 'rosbag2' metadata record)."""
    total = sum(counts.values())
    return {
        'version': ROSBAG2_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'relative_file_paths': [f['path'] for f in files],
        'duration': {'nanoseconds': max(0, end_ns - start_ns) if total else 0},
        'starting_time': {'nanoseconds_since_epoch': start_ns if total else 0},
        'message_count': total,
        'topics_with_message_count': [
            {'topic_metadata': {'name': t.name, 'type': t.type, 'serialization_format': t.serialization_format,
                                'offered_qos_profiles': t.offered_qos_profiles, 'type_description_hash': ''},
             'message_count': counts.get(t.name, 0)} for t in topics.values()],
        'compression_format': '',
        'compression_mode': '',
        'files': files,
        'custom_data': {},
        'ros_distro': os.environ.get('ROS_DISTRO', 'kilted'),
    }


class PackedChunkIndexes:
    """The writer's chunk-index list, kept as the serialized records.

    The mcap Writer keeps one ChunkIndex object per chunk until finish() writes the summary: about
    3.3 KB of Python objects per chunk (a dict of per-channel offsets), and with a flush every 0.5 s
    that is 12 MB an hour of recording. The same index as its record bytes is about 270 B. The
    Writer only appends to this list and, in finish(), iterates it calling index.write(builder).
    """

    class _Records:
        def __init__(self, data: bytes):
            self.data = data

        def write(self, builder: RecordBuilder) -> None:
            builder.write(self.data)

    def __init__(self):
        self._data = bytearray()
        self._count = 0

    def append(self, index) -> None:
        builder = RecordBuilder()
        index.write(builder)
        self._data += builder.end()
        self._count += 1

    def __len__(self) -> int:
        return self._count

    @property
    def nbytes(self) -> int:
        return len(self._data)

    def __iter__(self):
        if self._count:
            yield self._Records(bytes(self._data))


def _pack_chunk_indexes(writer: Writer) -> PackedChunkIndexes:
    packed = PackedChunkIndexes()
    if not isinstance(getattr(writer, '_Writer__chunk_indices', None), list):
        return packed  # a future mcap version: leave its own bookkeeping alone
    writer._Writer__chunk_indices = packed
    return packed


class McapFile:
    """One MCAP storage file. Schemas and channels are written when a topic is first created."""

    def __init__(self, path: str, chunk_size: int = 32 * 1024, compression: str = 'zstd',
                 flush_period_s: float = 0.5, fsync_period_s: float = 2.0,
                 clock: Callable[[], float] = time.monotonic):
        self.path = path
        kind = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, 'none': CompressionType.NONE}
        if compression not in kind:
            raise BagError(f"compression '{compression}' unknown: one of {', '.join(kind)}")
        self._stream = create_exclusive(path)  # never another recorder's file
        fsync_dir(os.path.dirname(path))       # the name survives a power cut
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=kind[compression])
        self.chunk_indexes = _pack_chunk_indexes(self._writer)  # bounded memory on long recordings
        self._writer.start(profile='ros2', library=LIBRARY)
        self._schemas: Dict[str, int] = {}
        self._channels: Dict[str, int] = {}
        self.topics: Dict[str, TopicInfo] = {}
        self.counts: Dict[str, int] = {}
        self._sequence: Dict[str, int] = {}
        self.start_ns: Optional[int] = None
        self.end_ns = 0
        self._clock = clock
        self._flush_period = flush_period_s
        self._fsync_period = fsync_period_s
        self._last_flush = self._last_sync = clock()
        self.syncs = 0
        self.closed = False

    def create_topic(self, topic: TopicInfo, msgdef: Optional[str] = None) -> None:
        if topic.name in self._channels:
            return
        if topic.type not in self._schemas:
            text = msgdef if msgdef is not None else cached_definition(topic.type)
            self._schemas[topic.type] = self._writer.register_schema(topic.type, 'ros2msg', text.encode())
        meta = {'offered_qos_profiles': topic.offered_qos_profiles}
        self._channels[topic.name] = self._writer.register_channel(
            topic.name, topic.serialization_format, self._schemas[topic.type], meta)
        self.topics[topic.name] = topic
        self.counts.setdefault(topic.name, 0)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int = 0) -> None:
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(f"{self.path}: topic '{topic}' written before create_topic")
        seq = self._sequence.get(topic, 0) + 1
        self._sequence[topic] = seq
        self._writer.add_message(channel, log_time=log_time_ns, data=bytes(data),
                                 publish_time=publish_time_ns or log_time_ns, sequence=seq)
        self.counts[topic] += 1
        self.start_ns = log_time_ns if self.start_ns is None else min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        self.maybe_flush()

    def maybe_flush(self) -> bool:
        """Flush (and fsync) when the period is up; call it from a timer too, so a quiet topic is not
        held back."""
        now = self._clock()
        if self._fsync_period > 0 and now - self._last_sync >= self._fsync_period:
            self.sync()
            return True
        if now - self._last_flush >= self._flush_period:
            self.flush()
            return True
        return False

    def flush(self) -> None:
        """The open chunk and the buffers to the kernel: survives a crash of this process."""
        self._writer.flush()
        self._last_flush = self._clock()

    def sync(self) -> None:
        """flush() and fsync: what was received so far survives a power cut."""
        self._writer.flush()
        os.fsync(self._stream.fileno())
        self._last_flush = self._last_sync = self._clock()
        self.syncs += 1

    @property
    def size_bytes(self) -> int:
        return self._stream.tell()

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def file_entry(self) -> dict:
        n = self.message_count
        start = self.start_ns or 0
        return {'path': os.path.basename(self.path), 'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': max(0, self.end_ns - start) if n else 0}, 'message_count': n}

    def close(self) -> None:
        if self.closed:
            return
        info = bag_information([self.file_entry()], self.topics, self.counts, self.start_ns or 0, self.end_ns)
        self._writer.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(info, sort_keys=False)})
        self._writer.finish()
        fsync_file(self._stream)
        self._stream.close()
        self.closed = True


class BagWriter:
    """A rosbag2 bag folder: <folder>/<name>_<i>.mcap files, rotated by size or time, and
    metadata.yaml written on close (and at each rotation, so a crash keeps the finished files listed).
    BagExists when the folder holds anything already: the caller picks another name."""

    def __init__(self, folder: str, max_bag_size_mb: float = 0.0, max_bag_duration_s: float = 0.0,
                 clock: Callable[[], float] = time.monotonic, **file_options):
        if os.path.exists(folder) and (not os.path.isdir(folder) or os.listdir(folder)):
            raise BagExists(f'{folder}: bag folder exists and is not empty')
        try:
            os.makedirs(folder, exist_ok=True)
            fsync_dir(os.path.dirname(os.path.abspath(folder)))  # the folder's name survives a power cut
        except OSError as exc:
            raise BagError(f'{folder}: cannot create bag folder: {exc.strerror}') from None
        self.folder = folder
        self.name = os.path.basename(os.path.normpath(folder))
        self._max_bytes = max_bag_size_mb * 1e6
        self._max_s = max_bag_duration_s
        self._clock = clock
        self._options = dict(file_options, clock=clock)
        self.topics: Dict[str, TopicInfo] = {}
        self._msgdefs: Dict[str, Optional[str]] = {}
        self.finished_files: List[McapFile] = []
        self._file: Optional[McapFile] = None
        self._opened_at = 0.0
        self._open_next()

    def _open_next(self) -> None:
        index = len(self.finished_files)
        self._file = McapFile(os.path.join(self.folder, f'{self.name}_{index}{EXTENSION}'), **self._options)
        self._opened_at = self._clock()
        for topic in self.topics.values():
            self._file.create_topic(topic, self._msgdefs[topic.name])

    @property
    def current(self) -> McapFile:
        return self._file

    def create_topic(self, topic: TopicInfo, msgdef: Optional[str] = None) -> None:
        if topic.name in self.topics:
            return
        self._file.create_topic(topic, msgdef)
        self.topics[topic.name] = topic
        self._msgdefs[topic.name] = msgdef

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int = 0) -> None:
        self._file.write(topic, data, log_time_ns, publish_time_ns)
        self._maybe_rotate()

    def _maybe_rotate(self) -> None:
        too_big = self._max_bytes > 0 and self._file.size_bytes >= self._max_bytes
        too_old = self._max_s > 0 and self._clock() - self._opened_at >= self._max_s
        if (too_big or too_old) and self._file.message_count:
            self._file.close()
            self.finished_files.append(self._file)
            self._write_metadata()
            self._open_next()

    def tick(self) -> None:
        """Periodic: flush (fsync) a due chunk and rotate by time even when no message arrives."""
        self._file.maybe_flush()
        self._maybe_rotate()

    def sync(self) -> None:
        """fsync the current file now (a fault, a phase change): nothing received so far is lost."""
        self._file.sync()

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self.finished_files) + self._file.message_count

    @property
    def size_bytes(self) -> int:
        return sum(os.path.getsize(f.path) for f in self.finished_files) + self._file.size_bytes

    def _all_files(self) -> List[McapFile]:
        return self.finished_files + ([self._file] if self._file and self._file.message_count else [])

    def _write_metadata(self, files: Optional[List[McapFile]] = None) -> None:
        files = self.finished_files if files is None else files
        counts: Dict[str, int] = {}
        for f in files:
            for k, v in f.counts.items():
                counts[k] = counts.get(k, 0) + v
        starts = [f.start_ns for f in files if f.start_ns is not None]
        info = bag_information([f.file_entry() for f in files], self.topics, counts,
                               min(starts) if starts else 0, max((f.end_ns for f in files), default=0))
        atomic_write_text(os.path.join(self.folder, 'metadata.yaml'),
                          yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))

    def close(self) -> None:
        if self._file is None:
            return
        files = self._all_files()
        self._file.close()
        if not self._file.message_count and self.finished_files:
            os.remove(self._file.path)  # an empty file opened by the last rotation (metadata.yaml fsyncs the folder)
        elif not self._file.message_count:
            files = [self._file]
        self._write_metadata(files)
        self._file = None
