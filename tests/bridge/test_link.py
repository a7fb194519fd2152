"""Connections from fcu_url, and re-opening after a socket or serial loss (real sockets and a pty)."""
import os
import pty
import socket
import threading
import time

import pytest
from mavpeer import Wire, decode_all

from kite_control.mavlink.bridge import Bridge, BridgeSettings
from kite_control.mavlink.link import parse_url

from helpers.procs import wait_for


@pytest.mark.parametrize('url,baud,expected', [
    ('udpin:0.0.0.0:14550', 57600, ('net', 'udpin:0.0.0.0:14550', 0)),
    ('tcp:127.0.0.1:5760', 57600, ('net', 'tcp:127.0.0.1:5760', 0)),
    ('/dev/ttyUSB0', 57600, ('serial', '/dev/ttyUSB0', 57600)),
    ('/dev/ttyUSB0,115200', 57600, ('serial', '/dev/ttyUSB0', 115200)),
])
def test_parse_url(url, baud, expected):
    assert parse_url(url, baud) == expected


@pytest.mark.parametrize('url,baud,words', [
    ('', 57600, 'empty'), ('udpin:0.0.0.0', 57600, 'PORT'), ('udpin:0.0.0.0:99999', 57600, 'port'),
    ('ttyUSB0', 57600, 'device path'), ('/dev/ttyUSB0', 12345, 'fcu_baud 12345'),
])
def test_parse_url_errors_name_the_problem(url, baud, words):
    with pytest.raises(ValueError, match=words):
        parse_url(url, baud)


def run_bridge(url, **kw):
    outputs = []
    b = Bridge(BridgeSettings(fcu_url=url, reconnect_interval_s=0.1, **kw), outputs.append)
    b.start()
    return b, outputs


def free_port(kind=socket.SOCK_STREAM) -> int:
    s = socket.socket(socket.AF_INET, kind)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_tcp_reconnects_after_the_peer_drops_the_connection():
    srv = socket.socket()
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(('127.0.0.1', 0))
    srv.listen(2)
    port = srv.getsockname()[1]
    b, _ = run_bridge(f'tcp:127.0.0.1:{port}')
    w = Wire()
    try:
        for round_ in range(2):
            srv.settimeout(10)
            conn, _ = srv.accept()
            conn.sendall(w.heartbeat() + w.attitude(100 + round_))
            assert wait_for(lambda r=round_: b.ctx.glider.autopilot_time_boot_ms == 100 + r, 10)
            # the bridge sends its own heartbeat down the same connection
            conn.settimeout(5)
            assert any(m.get_type() == 'HEARTBEAT' and m.get_srcSystem() == 255 for m in decode_all(conn.recv(4096)))
            conn.close()
        assert wait_for(lambda: b.ctx.counters.reconnects >= 1, 5)
        assert b.conn.losses >= 1
    finally:
        b.stop()
        srv.close()


def test_serial_device_reconnects_when_it_comes_back(tmp_path):
    link = tmp_path / 'ttyGLIDER'
    master, slave = pty.openpty()
    os.symlink(os.ttyname(slave), link)
    b, _ = run_bridge(str(link), fcu_baud=57600)
    w = Wire()
    try:
        assert wait_for(lambda: b.conn.is_open, 10), b.conn.error  # raw mode set before bytes arrive
        os.write(master, w.heartbeat() + w.attitude(1))
        assert wait_for(lambda: b.ctx.glider.autopilot_time_boot_ms == 1, 10)
        # unplug: the device goes away; plug a new one in under the same name
        os.close(slave)
        os.close(master)
        assert wait_for(lambda: b.conn.losses >= 1, 10), b.conn.error
        master, slave = pty.openpty()
        os.unlink(link)
        os.symlink(os.ttyname(slave), link)
        assert wait_for(lambda: b.conn.is_open and b.ctx.counters.reconnects >= 1, 10), b.conn.error
        os.write(master, w.attitude(2))
        assert wait_for(lambda: b.ctx.glider.autopilot_time_boot_ms == 2, 10)
    finally:
        b.stop()
        for fd in (master, slave):
            try:
                os.close(fd)
            except OSError:
                pass


def test_udp_bind_failure_is_reported_and_retried():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(('127.0.0.1', 0))
    port = blocker.getsockname()[1]
    b, _ = run_bridge(f'udpin:127.0.0.1:{port}')
    try:
        assert wait_for(lambda: 'cannot open' in b.conn.error, 5)
        assert not b.conn.is_open
        blocker.close()
        assert wait_for(lambda: b.conn.is_open, 5)
    finally:
        b.stop()
        blocker.close()


def test_udp_link_state_and_flood():
    port = free_port(socket.SOCK_DGRAM)
    b, outputs = run_bridge(f'udpin:127.0.0.1:{port}', heartbeat_timeout_s=0.5, flood_threshold_per_s=500,
                            max_publish_rate_hz=50)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    w = Wire()
    try:
        assert wait_for(lambda: b.conn.is_open, 5), b.conn.error
        tx.sendto(w.heartbeat(), ('127.0.0.1', port))
        assert wait_for(lambda: b.ctx.link.connected, 5)
        stop = threading.Event()

        def flood():
            k = 0
            while not stop.is_set():
                tx.sendto(b''.join(w.attitude(k + i) for i in range(20)), ('127.0.0.1', port))
                k += 20
                time.sleep(0.001)
        t = threading.Thread(target=flood)
        t.start()
        try:
            assert wait_for(lambda: b.ctx.counters.flood_windows >= 1 and b.ctx.counters.rate_limited > 100, 10)
        finally:
            stop.set()
            t.join()
        assert wait_for(lambda: not b.ctx.link.connected, 5)  # attitude floods are no heartbeat
        assert {'link'} in outputs
    finally:
        b.stop()
        tx.close()


def test_a_bad_url_never_opens_and_says_why():
    b = Bridge(BridgeSettings(fcu_url='udpin:localhost'))
    assert not b.conn.ensure_open()
    assert 'HOST:PORT' in b.conn.error and 'HOST:PORT' in b.status()['connection_error']
    b.step(0.0)  # the loop runs without a connection
    assert b.release(9, 1900, 0.1, 0).message.startswith('refused: no connection')
