"""What survives a power cut: exclusive creation, fsync of files and folders, atomic replacement
(plain Python).

A write() reaches only the page cache; after a power cut the disk holds what was fsynced, and a
new or renamed name only once its folder was fsynced too. So: a bag file is created with O_EXCL
(two recorders never share one), its folder fsynced so the name survives; metadata.yaml and
recovered files are written to a temporary name, fsynced, renamed over the old one and the folder
fsynced, so a reader finds the old version or the new one, never half of one.
"""
from __future__ import annotations

import os
import shutil
from typing import BinaryIO, Tuple

from kite_control.bag.storage import BagError


class BagExists(BagError):
    """The bag folder or file is already there (another recorder, or an earlier run): pick another name."""


def fsync_dir(path: str) -> None:
    """Make the names in folder `path` (files created, renamed or removed in it) durable."""
    fd = os.open(path or '.', os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def create_exclusive(path: str) -> BinaryIO:
    """A new file opened for writing; BagExists if the name is taken (never truncates anything)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_CLOEXEC', 0), 0o644)
    except FileExistsError:
        raise BagExists(f'{path}: exists already (another recorder, or an earlier bag): not overwritten') from None
    except OSError as exc:
        raise BagError(f'{path}: cannot create: {exc.strerror}') from None
    return os.fdopen(fd, 'wb')


def fsync_file(stream: BinaryIO) -> None:
    stream.flush()
    os.fsync(stream.fileno())


def _temporary(path: str) -> Tuple[str, BinaryIO]:
    tmp = f'{path}.{os.getpid()}.tmp'
    try:
        return tmp, create_exclusive(tmp)
    except BagExists:  # left by an earlier process of the same pid that died: ours to replace
        os.remove(tmp)
        return tmp, create_exclusive(tmp)


def atomic_write_bytes(path: str, data: bytes) -> None:
    """Replace `path` with `data` so that after a crash or power cut it holds the old or the new
    content entirely (temporary file, fsync, rename, fsync of the folder)."""
    tmp, stream = _temporary(path)
    try:
        with stream:
            stream.write(data)
            fsync_file(stream)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    fsync_dir(os.path.dirname(path))


def atomic_write_text(path: str, text: str) -> None:
    atomic_write_bytes(path, text.encode('utf-8'))


def keep_copy(path: str, copy_path: str) -> None:
    """copy_path becomes a second name of path's content (a hard link; a durable copy where links
    are not supported), before path is replaced."""
    try:
        os.link(path, copy_path)
    except OSError:
        with open(path, 'rb') as src, create_exclusive(copy_path) as dst:
            shutil.copyfileobj(src, dst)
            fsync_file(dst)
    fsync_dir(os.path.dirname(copy_path))


def inside(folder: str, relative: str) -> bool:
    """True if folder/relative (symbolic links resolved) is within folder."""
    if os.path.isabs(relative):
        return False
    root = os.path.realpath(folder)
    target = os.path.realpath(os.path.join(folder, relative))
    return os.path.commonpath([root, target]) == root and target != root
