"""The byte link to the autopilot from an fcu_url (pymavlink forms), re-opened after a loss, and the
link state from the autopilot's HEARTBEAT with a timeout (plain Python).

udpin:/udpout:/udp:/udpbcast:/tcp:/tcpin: go through pymavlink.mavutil. A serial device
(`/dev/ttyUSB0`, with fcu_baud, or pymavlink's `/dev/ttyUSB0,57600`) is opened with termios here,
because mavutil's serial port needs pyserial, which this environment does not ship.
"""
from __future__ import annotations

import errno
import math
import os
import select
import socket
import termios
import threading
import time
import tty
from typing import Callable, List, Optional, Tuple

from pymavlink import mavutil

from kite_control.mavlink import mavlink

_NET = ('udpin:', 'udpout:', 'udp:', 'udpbcast:', 'tcp:', 'tcpin:')
_BAUDS = {b: getattr(termios, f'B{b}') for b in (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)
          if hasattr(termios, f'B{b}')}


class LinkLost(Exception):
    """The serial device or socket went away; the connection will be re-opened."""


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
    if baud not in _BAUDS:
        raise ValueError(f"fcu_baud {baud} not supported: one of {', '.join(map(str, sorted(_BAUDS)))}")
    if not device.startswith('/'):
        raise ValueError(f"fcu_url '{url}': not a pymavlink network form ({', '.join(_NET)}) nor a device path")
    return 'serial', device, baud


class SerialPort:
    """A raw 8N1 serial device (or pty) opened non-blocking with termios."""

    def __init__(self, device: str, baud: int):
        self.fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            tty.setraw(self.fd)
            attrs = termios.tcgetattr(self.fd)
            attrs[4] = attrs[5] = _BAUDS[baud]
            attrs[2] |= termios.CLOCAL | termios.CREAD
            attrs[2] &= ~termios.CRTSCTS
            termios.tcsetattr(self.fd, termios.TCSANOW, attrs)
        except termios.error:
            pass  # a pty or an adapter without line settings still carries bytes

    def read(self) -> bytes:
        try:
            data = os.read(self.fd, 4096)
        except BlockingIOError:
            return b''
        except OSError as exc:
            raise LinkLost(f'serial read: {exc.strerror}') from None
        if data == b'':
            raise LinkLost('serial device closed')
        return data

    def write(self, buf: bytes) -> None:
        try:
            os.write(self.fd, buf)
        except BlockingIOError:
            pass  # output buffer full: drop, the next set-point follows soon
        except OSError as exc:
            raise LinkLost(f'serial write: {exc.strerror}') from None

    def close(self) -> None:
        try:
            os.close(self.fd)
        except OSError:
            pass


class Connection:
    """Reads chunks of bytes and writes encoded messages; re-opens itself after a loss or failed open."""

    def __init__(self, url: str, baud: int = 57600, source_system: int = 255, source_component: int = 190,
                 reconnect_interval_s: float = 1.0, clock: Callable[[], float] = time.monotonic):
        self.url = url
        try:
            self.kind, self.target, self.baud = parse_url(url, baud)
            self.config_error = ''
        except ValueError as exc:  # never opens; the node stays up and reports why
            self.kind, self.target, self.baud = 'invalid', url, baud
            self.config_error = str(exc)
        self.reconnect_interval_s = reconnect_interval_s
        self._clock = clock
        self._port = None          # mavutil object (net) or SerialPort
        self._next_attempt = 0.0
        self._lock = threading.Lock()
        self.error = self.config_error
        self.opens = 0
        self.losses = 0
        self.datagram = self.kind == 'net' and self.target.startswith('udp')
        # the encoder writes through this object (file.write); its seq and sign state live here
        self.mav = mavlink.MAVLink(self, srcSystem=source_system, srcComponent=source_component)

    @property
    def is_open(self) -> bool:
        return self._port is not None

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
            if self.kind == 'serial':
                self._port = SerialPort(self.target, self.baud)
            else:
                self._port = mavutil.mavlink_connection(self.target, source_system=self.mav.srcSystem,
                                                        source_component=self.mav.srcComponent, retries=0,
                                                        reconnect_delay=0)
        except (OSError, ValueError) as exc:
            self.error = f'cannot open {self.url}: {getattr(exc, "strerror", None) or exc}'
            self._port = None
            return False
        if self.datagram:
            try:  # room for a burst of datagrams while the reader is descheduled
                self._port.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
            except OSError:
                pass
        self.opens += 1
        self.error = ''
        return True

    def _fd(self) -> Optional[int]:
        p = self._port
        if isinstance(p, SerialPort):
            return p.fd
        port = getattr(p, 'port', None)
        if port is not None:
            return port.fileno()
        return getattr(p, 'fd', None)

    def read(self, timeout_s: float, wake_fd: Optional[int] = None) -> List[Tuple[bytes, bool]]:
        """Chunks received within timeout_s, each with end_of_packet (a whole datagram). A byte on wake_fd
        ends the wait early (something is to be sent)."""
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

    def _read_ready(self) -> List[Tuple[bytes, bool]]:
        p = self._port
        if isinstance(p, SerialPort):
            data = p.read()
            return [(data, False)] if data else []
        if self.datagram:
            out = []
            for _ in range(256):
                data = p.recv()
                if not data:
                    break
                out.append((bytes(data), True))
            return out
        sock = getattr(p, 'port', None)  # tcp / tcpin: read the socket ourselves to see EOF
        if sock is None:
            p.recv(1)  # tcpin: accept a client
            return []
        try:
            data = sock.recv(4096)
        except BlockingIOError:
            return []
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                return []
            raise LinkLost(f'tcp: {exc.strerror}') from None
        if not data:
            raise LinkLost('tcp: peer closed the connection')
        return [(data, False)]

    def write(self, buf: bytes) -> None:
        p = self._port
        if p is None:
            return
        try:
            p.write(bytes(buf))
        except LinkLost as exc:
            self._lost(str(exc))
        except OSError as exc:
            self._lost(f'{self.url}: write: {exc.strerror}')

    def send(self, msg) -> None:
        """Pack (own seq, MAVLink 2) and write one message; safe from several threads."""
        with self._lock:
            if self._port is None:
                return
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
