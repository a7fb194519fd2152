"""The byte ports under a Connection (plain Python): UDP of our own, pymavlink's TCP and serial.

UDP is not pymavlink's mavudp: its udpin sends every outgoing frame to every address it has heard
from, so a laptop that sends one datagram to the bridge gets a copy of every set-point after it.
UdpPort answers one peer: the address of the last datagram that carried a frame the bridge
accepted from its autopilot (accept_peer), so nothing goes to an address that only sent garbage,
foreign frames or unsigned ones.
"""
from __future__ import annotations

import errno
import socket
from typing import List, Optional, Tuple

Address = Tuple[str, int]


class LinkLost(Exception):
    """The serial device or socket went away; the connection will be re-opened."""


def _resolve(host: str, port: int) -> Address:
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)
    except socket.gaierror as exc:
        raise OSError(exc.errno, f'{host}: {exc.strerror}') from None
    return infos[0][4][:2]


def is_loopback(host: str) -> bool:
    try:
        return _resolve(host, 0)[0].startswith('127.')
    except OSError:
        return False


class UdpPort:
    """udpin:/udp: listen on HOST:PORT; udpout: send to HOST:PORT; udpbcast: broadcast to HOST:PORT
    until the autopilot has answered."""

    def __init__(self, scheme: str, host: str, port: int, receive_buffer_bytes: int = 1 << 20):
        self.scheme = scheme
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setblocking(False)
            self.dest: Optional[Address] = None
            if scheme in ('udpin', 'udp'):
                self.sock.bind(_resolve(host, port))  # no SO_REUSEADDR: a second bridge on the port fails
            else:
                self.dest = _resolve(host, port)
                if scheme == 'udpbcast':
                    self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            try:  # room for a burst of datagrams while the reader is descheduled
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer_bytes)
            except OSError:
                pass
        except OSError:
            self.sock.close()
            raise
        self.peer: Optional[Address] = None

    def fileno(self) -> int:
        return self.sock.fileno()

    def receive(self, limit: int = 256) -> List[Tuple[bytes, Address]]:
        out = []
        for _ in range(limit):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                if exc.errno == errno.ECONNREFUSED:  # udpout: the last datagram found nobody listening
                    continue
                raise
            out.append((data, addr))
        return out

    def accept_peer(self, addr: Address) -> None:
        """addr sent a frame the bridge accepted from its autopilot: answers go there from now on."""
        if self.scheme != 'udpout':  # udpout keeps the address it was given
            self.peer = addr

    def write(self, buf: bytes) -> None:
        target = self.peer or self.dest
        if target is None:
            return  # udpin before the autopilot was heard: nobody to answer
        try:
            self.sock.sendto(buf, target)
        except (BlockingIOError, InterruptedError):
            pass  # send buffer full: the next set-point follows soon
        except OSError as exc:
            if exc.errno == errno.EBADF:
                raise
            # ENETUNREACH, ECONNREFUSED, EPERM...: a datagram lost, as on any UDP link

    def close(self) -> None:
        self.sock.close()


def open_serial(device: str, baud: int, source_system: int, source_component: int):
    """pymavlink's serial port (pyserial: 8N1, raw, no flow control), reads and writes non-blocking."""
    from pymavlink import mavutil
    port = mavutil.mavserial(device, baud=baud, source_system=source_system, source_component=source_component)
    port.port.write_timeout = 0  # never block the I/O loop on a stalled radio: a frame is dropped instead
    return port


def read_serial(port) -> bytes:
    import serial
    try:
        data = port.recv(4096)
    except serial.SerialException as exc:  # EIO after an unplug, or "readiness ... no data"
        raise LinkLost(f'serial read: {exc}') from None
    return bytes(data)


def write_serial(port, buf: bytes) -> None:
    port.write(buf)  # pymavlink catches the exception and marks the port dead
    if port.portdead:
        raise LinkLost('serial write: device is gone')


def read_tcp(port) -> List[Tuple[bytes, bool, None]]:
    """pymavlink's tcp:/tcpin: socket, read directly so that a closed peer (EOF) is seen."""
    sock = getattr(port, 'port', None)
    if sock is None:
        port.recv(1)  # tcpin: accept a client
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
    return [(data, False, None)]
