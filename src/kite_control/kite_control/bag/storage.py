"""The storage-plugin interface (after rosbag2's): what a bag backend writes and reads.

A bag is a folder with metadata.yaml and one or more storage files (rotation), or one storage
file on its own. Only the MCAP backend exists; `open_writer`/`open_reader` pick it by name.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, List, Protocol


class BagError(Exception):
    """A bag cannot be written or read; str() names the file and what is wrong with it."""


@dataclass(frozen=True)
class TopicInfo:
    name: str
    type: str                     # 'pkg/msg/Type'
    serialization_format: str     # 'cdr'
    offered_qos_profiles: str     # rosbag2 YAML list of the publishers' QoS
    message_count: int = 0


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    data: bytes                   # CDR-serialized message, as received
    log_time_ns: int              # when the recorder received it
    publish_time_ns: int
    sequence: int = 0


class StorageWriter(Protocol):
    path: str

    def create_topic(self, topic: TopicInfo, msgdef: str) -> None: ...

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int = 0) -> None: ...

    def flush(self) -> None: ...

    @property
    def size_bytes(self) -> int: ...

    def close(self) -> None: ...


class StorageReader(Protocol):
    path: str
    truncated: bool               # the file ended early (crash): only what was readable is yielded
    problems: List[str]

    def topics(self) -> List[TopicInfo]: ...

    def messages(self) -> Iterator[BagMessage]: ...


STORAGE_IDENTIFIER = 'mcap'
EXTENSION = '.mcap'
