"""The writer's memory stays bounded on long recordings: the per-chunk index is kept as its record bytes
(about 270 B) instead of the mcap library's ChunkIndex objects (about 3.3 KB each, 12 MB an hour)."""
import os
import tracemalloc

from mcap.reader import make_reader

from kite_control.bag.mcap_writer import BagWriter, qos_profile_dict, qos_yaml
from kite_control.bag.storage import TopicInfo


def _record(folder, seconds, rate=400, topics=19):
    t = [0.0]
    w = BagWriter(folder, clock=lambda: t[0], flush_period_s=0.5)
    names = [f'/t{i}' for i in range(topics)]
    for n in names:
        w.create_topic(TopicInfo(n, 'std_msgs/msg/String', 'cdr', qos_yaml([qos_profile_dict()])), 'string data\n')
    payload = [os.urandom(120) for _ in range(50)]
    k = 0
    for sec in range(seconds):
        for j in range(rate):
            t[0] = sec + j / rate
            w.write(names[k % topics], payload[k % 50], int(t[0] * 1e9))
            k += 1
        w.tick()
    return w, k


def test_chunk_indexes_are_packed_and_the_summary_still_lists_every_chunk(tmp_path):
    w, n = _record(str(tmp_path / 'b'), 30)
    packed = w.current.chunk_indexes
    assert len(packed) > 50
    assert packed.nbytes / len(packed) < 400
    w.close()
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count > 50
        assert summary.statistics.message_count == n
        # the indexes point at the chunks: read through them (the indexed reader uses chunk indexes)
        assert sum(1 for _ in reader.iter_messages()) == n
        assert all(len(ci.message_index_offsets) == 19 for ci in summary.chunk_indexes[1:-1])


def test_python_memory_per_chunk_is_small(tmp_path):
    tracemalloc.start()
    try:
        w, _ = _record(str(tmp_path / 'warm'), 5)
        before, chunks_before = tracemalloc.get_traced_memory()[0], len(w.current.chunk_indexes)
        names = list(w.topics)
        for sec in range(5, 65):  # the same file goes on, a chunk a second, every topic in each chunk
            for j in range(400):
                w.write(names[j % len(names)], b'x' * 120, int((sec + j / 400) * 1e9))
            w.current.flush()
        after, chunks = tracemalloc.get_traced_memory()[0], len(w.current.chunk_indexes)
    finally:
        tracemalloc.stop()
    w.close()
    grown = chunks - chunks_before
    assert grown >= 60
    assert (after - before) / grown < 600, f'{(after - before) / grown:.0f} B per chunk'
