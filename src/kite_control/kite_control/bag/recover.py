"""Recovery after a crash: rewrite the readable part of cut-short MCAP files as finished files.

`python -m kite_control.bag.recover BAG` (a bag folder or one .mcap file): each truncated file is
read up to its last whole chunk, written again with summary, CRCs and the 'rosbag2' record, and
the original kept as <name>.mcap.truncated; the folder's metadata.yaml is rewritten to list all
files. Our own reader (replay, report, identify) needs no recovery; ros2 bag and rosbags do.

Nothing is lost on the way, even if recovery itself is cut short: the new file is written under a
temporary name and fsynced, the original gets its second name (.truncated) before the new one
replaces it by an atomic rename, and metadata.yaml is replaced the same way. A metadata.yaml that
lists a file outside the bag folder ('../x.mcap', an absolute path, a link out) is refused before
anything is written.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import List

import yaml

from kite_control.bag.durable import atomic_write_text, fsync_dir, keep_copy
from kite_control.bag.mcap_reader import BagReader, McapFileReader
from kite_control.bag.mcap_writer import McapFile, bag_information
from kite_control.bag.storage import BagError


def _free_name(path: str) -> str:
    if not os.path.exists(path):
        return path
    k = 1
    while os.path.exists(f'{path}.{k}'):
        k += 1
    return f'{path}.{k}'


def recover_file(path: str) -> McapFile:
    """Rewrite one file if it is truncated; return a closed McapFile describing it either way."""
    src = McapFileReader(path)
    schemas = src.schemas()
    topics = {t.name: t for t in src.topics()}
    tmp = path + '.recovering'
    if os.path.exists(tmp):
        os.remove(tmp)  # our own temporary file from a recovery that was cut short
    out = McapFile(tmp, flush_period_s=1e9, fsync_period_s=0)
    try:
        for t in topics.values():
            out.create_topic(t, schemas.get(t.type))
        for m in src.messages():
            out.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        out.close()  # fsynced
    except BaseException:
        os.remove(tmp)
        raise
    if src.truncated:
        keep_copy(path, _free_name(path + '.truncated'))
        os.replace(tmp, path)
        fsync_dir(os.path.dirname(path))
    else:
        os.remove(tmp)
    out.path = path
    out.was_truncated = src.truncated
    return out


def recover(path: str) -> List[str]:
    """Recover a bag folder or file; returns what was done, one line per file."""
    reader = BagReader(path)
    if reader.refused:
        raise BagError(f"{os.path.join(path, 'metadata.yaml')}: lists {', '.join(map(repr, reader.refused))}, "
                       'outside the bag folder: refused, nothing rewritten')
    done, files = [], []
    for f in reader.files:
        out = recover_file(f.path)
        files.append(out)
        state = 'recovered' if out.was_truncated else 'intact'
        done.append(f'{f.path}: {state}, {out.message_count} messages')
    if os.path.isdir(path):
        counts, topics = {}, {}
        for f in files:
            topics.update(f.topics)
            for k, v in f.counts.items():
                counts[k] = counts.get(k, 0) + v
        starts = [f.start_ns for f in files if f.start_ns is not None]
        info = bag_information([f.file_entry() for f in files], topics, counts,
                               min(starts) if starts else 0, max((f.end_ns for f in files), default=0))
        atomic_write_text(os.path.join(path, 'metadata.yaml'),
                          yaml.safe_dump({'rosbag2_bagfile_information': info}, sort_keys=False))
    return done


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m kite_control.bag.recover', description=__doc__.split('\n')[0])
    parser.add_argument('bag', help='bag folder or .mcap file')
    args = parser.parse_args(argv)
    try:
        for line in recover(args.bag):
            print(line)
    except BagError as exc:
        print(f'recover: {exc}', file=sys.stderr)
        return 2
    except OSError as exc:
        print(f'recover: {exc.filename or args.bag}: {exc.strerror}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
