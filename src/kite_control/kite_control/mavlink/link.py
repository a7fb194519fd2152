"""The byte link to the autopilot from an fcu_url (pymavlink forms), re-opened after a loss, and the
link state from the autopilot's HEARTBEAT with a timeout (plain Python).

udpin:/udp:/udpout:/udpbcast: are ports.UdpPort (answers go only to the autopilot's address);
tcp:/tcpin: are pymavlink's sockets; a serial device (`/dev/ttyUSB0` with fcu_baud, or pymavlink's
`/dev/ttyUSB0,57600`) is pymavlink's mavserial on pyserial. With a signing key every outgoing frame
is signed (signing.py).
"""
from __future__ import annotations

import math
import os
import select
import threading
import time
from typing import Callable, List, Optional, Tuple

from pymavlink import mavutil

from kite_control.mavlink import mavlink
from kite_control.mavlink.ports import LinkLost, UdpPort, is_loopback, open_serial, read_serial, read_tcp, write_serial
from kite_control.mavlink.signing import refresh_timestamp, sign_outgoing

__all__ = ['Connection', 'LinkLost', 'LinkMonitor', 'parse_url']

_UDP = ('udpin:', 'udpout:', 'udp:', 'udpbcast:')
_NET = _UDP + ('tcp:', 'tcpin:')
BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)
Chunk = Tuple[bytes, bool, Optional[Tuple[str, int]]]  # (bytes, a whole datagram, the sender's address)


def parse_url(url: str, baud: int) -> Tuple[str, str, int]:
    """('net', url, 0) or ('serial', device, baud); raises ValueError naming what is wrong."""
    url = url.strip()
    if not url:
        raise ValueError("fcu_url is empty: expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or a device")
    if url.startswith(_NET):
        scheme, _, rest = url.partition(':')
        host, _, port = rest.rpartition(':')
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"fcu_url '{url}': expected {scheme}:HOST:PORT with a port 1..65535")
        return 'net', url, 0
    if url.startswith('serial:'):
        url = url[len('serial:'):]
    device, _, b = url.partition(',')
    if b:
        if not b.isdigit():
            raise ValueError(f"fcu_url '{url}': baud after the comma must be a number")
        baud = int(b)
    if baud not in BAUDS:
        raise ValueError(f"fcu_baud {baud} not supported: one of {', '.join(map(str, BAUDS))}")
    if not device.startswith('/'):
        raise ValueError(f"fcu_url '{url}': not a pymavlink network form ({', '.join(_NET)}) nor a device path")
    return 'serial', device, baud


def exposure(url: str) -> str:
    """Why a listening UDP url is reachable from other machines ('' when it is not)."""
    if not url.startswith(('udpin:', 'udp:')):
        return ''
    host = url.split(':')[1]
    if is_loopback(host):
        return ''
    return f'{url} listens beyond this machine ({host})'


class Connection:
    """Reads chunks of bytes and writes encoded messages; re-opens itself after a loss or failed open."""

    def __init__(self, url: str, baud: int = 57600, source_system: int = 255, source_component: int = 190,
                 reconnect_interval_s: float = 1.0, clock: Callable[[], float] = time.monotonic,
                 signing_key: Optional[bytes] = None, signing_link_id: int = 0):
        self.url = url
        try:
            self.kind, self.target, self.baud = parse_url(url, baud)
            self.config_error = ''
        except ValueError as exc:  # never opens; the node stays up and reports why
            self.kind, self.target, self.baud = 'invalid', url, baud
            self.config_error = str(exc)
        self.reconnect_interval_s = reconnect_interval_s
        self._clock = clock
        self._port = None          # UdpPort, mavutil tcp socket or mavserial
        self._next_attempt = 0.0
        self._lock = threading.Lock()
        self.error = self.config_error
        self.opens = 0
        self.losses = 0
        self.datagram = self.kind == 'net' and self.target.startswith(_UDP)
        # the encoder writes through this object (file.write); its seq and sign state live here
        self.mav = mavlink.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        self.signing = signing_key is not None
        if signing_key is not None:
            sign_outgoing(self.mav, signing_key, signing_link_id)

    @property
    def is_open(self) -> bool:
        return self._port is not None

    def _open(self):
        if self.kind == 'serial':
            return open_serial(self.target, self.baud, self.mav.srcSystem, self.mav.srcComponent)
        if self.datagram:
            scheme, host, port = self.target.split(':')
            return UdpPort(scheme, host, int(port))
        return mavutil.mavlink_connection(self.target, source_system=self.mav.srcSystem,
                                          source_component=self.mav.srcComponent, retries=0, reconnect_delay=0)

    def ensure_open(self) -> bool:
        if self._port is not None:
            return True
        if self.config_error:
            return False
        now = self._clock()
        if now < self._next_attempt:
            return False
        self._next_attempt = now + self.reconnect_interval_s
        try:
            self._port = self._open()
        except (OSError, ValueError) as exc:  # serial.SerialException is an OSError
            self.error = f'cannot open {self.url}: {getattr(exc, "strerror", None) or exc}'
            self._port = None
            return False
        self.opens += 1
        self.error = ''
        return True

    def _fd(self) -> Optional[int]:
        p = self._port
        if isinstance(p, UdpPort):
            return p.fileno()
        port = getattr(p, 'port', None)
        if port is not None:
            return port.fileno()
        return getattr(p, 'fd', None)

    def read(self, timeout_s: float, wake_fd: Optional[int] = None) -> List[Chunk]:
        """Chunks received within timeout_s: (bytes, end_of_packet: a whole datagram, sender address or
        None). A byte on wake_fd ends the wait early (something is to be sent)."""
        if not self.ensure_open():
            time.sleep(min(timeout_s, 0.05))
            return []
        fd = self._fd()
        try:
            if fd is not None:
                fds = [fd] if wake_fd is None else [fd, wake_fd]
                ready, _, _ = select.select(fds, [], [], timeout_s)
                if wake_fd in ready:
                    try:
                        os.read(wake_fd, 4096)
                    except BlockingIOError:
                        pass
                if fd not in ready:
                    return []
            return self._read_ready()
        except LinkLost as exc:
            self._lost(str(exc))
        except (OSError, ValueError) as exc:
            self._lost(f'{self.url}: {getattr(exc, "strerror", None) or exc}')
        return []

    def _read_ready(self) -> List[Chunk]:
        p = self._port
        if isinstance(p, UdpPort):
            return [(data, True, addr) for data, addr in p.receive()]
        if self.kind == 'serial':
            data = read_serial(p)
            return [(data, False, None)] if data else []
        return read_tcp(p)

    def accept_peer(self, addr) -> None:
        """The datagram from addr carried an accepted autopilot frame: answer that address."""
        p = self._port
        if isinstance(p, UdpPort) and addr is not None:
            p.accept_peer(addr)

    @property
    def peer(self) -> str:
        p = self._port
        addr = getattr(p, 'peer', None) or getattr(p, 'dest', None)
        return f'{addr[0]}:{addr[1]}' if addr else ''

    def write(self, buf: bytes) -> None:
        p = self._port
        if p is None:
            return
        try:
            if self.kind == 'serial':
                write_serial(p, bytes(buf))
            else:
                p.write(bytes(buf))
        except LinkLost as exc:
            self._lost(str(exc))
        except OSError as exc:
            self._lost(f'{self.url}: write: {exc.strerror}')

    def send(self, msg) -> None:
        """Pack (own seq, MAVLink 2, signed with a key) and write one message; safe from several threads."""
        with self._lock:
            if self._port is None:
                return
            refresh_timestamp(self.mav)
            self.mav.send(msg)

    def _lost(self, why: str) -> None:
        self.error = why
        self.losses += 1
        self.close()
        self._next_attempt = self._clock() + self.reconnect_interval_s

    def close(self) -> None:
        p, self._port = self._port, None
        if p is not None:
            try:
                p.close()
            except OSError:
                pass


class LinkMonitor:
    """Connected while the autopilot's HEARTBEAT arrives within timeout_s."""

    def __init__(self, timeout_s: float = 3.0):
        self.timeout_s = timeout_s
        self.connected = False
        self.last_heartbeat_s: Optional[float] = None
        self.heartbeats = 0
        self.losses = 0

    def heartbeat(self, now_s: float) -> bool:
        """Record a heartbeat; True if the link just came up."""
        self.last_heartbeat_s = now_s
        self.heartbeats += 1
        was, self.connected = self.connected, True
        return not was

    def check(self, now_s: float) -> bool:
        """True if the link just went down (no heartbeat for timeout_s)."""
        if self.connected and self.age(now_s) > self.timeout_s:
            self.connected = False
            self.losses += 1
            return True
        return False

    def age(self, now_s: float) -> float:
        return math.inf if self.last_heartbeat_s is None else now_s - self.last_heartbeat_s
