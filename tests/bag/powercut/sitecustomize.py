"""Loaded first by a process started with this folder on PYTHONPATH and KITE_POWERCUT_DIR set (the
recorder in tests/bag/test_power_cut.py): it keeps what a power cut would leave on the disk.

A write() only reaches the page cache; the disk holds a file's bytes as of its last fsync, and a
folder's names as of the folder's last fsync. So each os.fsync/os.fdatasync of a file copies the
file's whole content at that moment to KITE_POWERCUT_DIR/inodes/<inode>, and each fsync of a folder
records its names -> inodes in KITE_POWERCUT_DIR/dirs/<n>.json. powercut_view() in the test
rebuilds the folder from those: bytes written but never fsynced are not in it, nor are names never
made durable."""
import hashlib
import json
import os
import stat

_OUT = os.environ.get('KITE_POWERCUT_DIR')


def _atomic(path: str, data: bytes) -> None:
    tmp = f'{path}.tmp'
    with open(tmp, 'wb') as f:
        f.write(data)
    os.replace(tmp, path)


def _snapshot(fd: int) -> None:
    st = os.fstat(fd)
    where = os.readlink(f'/proc/self/fd/{fd}')
    if stat.S_ISDIR(st.st_mode):
        names = {}
        for name in os.listdir(where):
            try:
                names[name] = os.lstat(os.path.join(where, name)).st_ino
            except OSError:
                pass
        key = hashlib.sha1(where.encode()).hexdigest()[:16]
        _atomic(os.path.join(_OUT, 'dirs', f'{key}.json'), json.dumps({'path': where, 'names': names}).encode())
    elif stat.S_ISREG(st.st_mode):
        with open(f'/proc/self/fd/{fd}', 'rb') as f:  # the same file, opened for reading
            _atomic(os.path.join(_OUT, 'inodes', str(st.st_ino)), f.read())


def _durable(real):
    def fsync(fd):
        real(fd)
        _snapshot(fd)
    return fsync


if _OUT:
    os.makedirs(os.path.join(_OUT, 'inodes'), exist_ok=True)
    os.makedirs(os.path.join(_OUT, 'dirs'), exist_ok=True)
    os.fsync = _durable(os.fsync)
    os.fdatasync = _durable(os.fdatasync)
