"""The console's web server: static page and one WebSocket (/ws), in an asyncio thread (no rclpy).

It talks to the ROS side only through a backend object:
  backend.hello() -> dict            first frame to a new page (parameters, replay flag, ...)
  backend.frame() -> dict            the live frame, sent to every page at the frame rate
  backend.submit(Command, origin) -> concurrent.futures.Future[Outcome]
  backend.refused(Command|None, origin, reason)   log + publish a command refused before it went out
"""
from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from typing import Callable, Dict, Optional, Set

from websockets.asyncio.server import ServerConnection, broadcast, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from kite_control.console.auth import COOKIE, check_request, presented_token
from kite_control.console.commands import Outcome, parse_command, result_frame
from kite_control.console.ratelimit import TokenBucket, frame_period_s
from kite_control.console.static import load_static, lookup

COMMAND_TIMEOUT_S = 5.0
MAX_IN_FLIGHT = 2


def _clean(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def to_json(obj) -> str:
    try:
        return json.dumps(obj, separators=(',', ':'), allow_nan=False)
    except ValueError:  # a NaN slipped through: JSON.parse in the page would drop the whole frame
        return json.dumps(_clean(obj), separators=(',', ':'), allow_nan=False)


def origin_of(connection: ServerConnection) -> str:
    addr = connection.remote_address
    return f'console {addr[0]}:{addr[1]}' if addr else 'console'


class ConsoleServer:
    def __init__(self, backend, host: str, port: int, token: str = '', rate_hz: float = 20.0,
                 static_root: Optional[str] = None, log: Callable[[str], None] = print,
                 command_rate_hz: float = 5.0):
        self.backend = backend
        self.host, self.port, self.token = host, int(port), token
        self.period_s = frame_period_s(rate_hz)
        self.files = load_static(static_root) if static_root else load_static()
        self.log = log
        self.command_rate_hz = command_rate_hz
        self.clients: Set[ServerConnection] = set()
        # flow control: a page MAX_IN_FLIGHT frames behind its acks skips frames, not queues them (docs/console.md)
        self.acked: Dict[ServerConnection, int] = {}
        self.seq = 0
        self.frames_sent = 0
        self.frames_skipped = 0
        self.refused_requests = 0
        self.error: Optional[str] = None
        self._loop: Optional[asyncio.AbstractEventLoop] = None
        self._stop: Optional[asyncio.Event] = None
        self._ready = threading.Event()
        self._thread: Optional[threading.Thread] = None

    # --- lifecycle -------------------------------------------------------------------------
    def start(self, timeout_s: float = 10.0) -> bool:
        """Start the server thread; True once listening, False (and .error) if it could not bind."""
        self._thread = threading.Thread(target=self._run, name='console-server', daemon=True)
        self._thread.start()
        self._ready.wait(timeout_s)
        return self.error is None and self._ready.is_set()

    def stop(self, timeout_s: float = 5.0) -> None:
        if self._loop and self._stop and not self._loop.is_closed():
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread:
            self._thread.join(timeout_s)

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except OSError as exc:
            self.error = f'cannot listen on {self.host}:{self.port}: {exc.strerror or exc}'
        except Exception as exc:  # keep the node alive; the error shows on /diagnostics
            self.error = f'console server stopped: {exc!r}'
        finally:
            self._ready.set()

    async def _main(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        async with serve(self._handler, self.host, self.port, process_request=self._process_request,
                         max_size=8192, ping_interval=10, ping_timeout=10, server_header=None) as server:
            self.port = server.sockets[0].getsockname()[1]
            self._ready.set()
            ticker = asyncio.create_task(self._tick())
            await self._stop.wait()
            ticker.cancel()

    # --- HTTP: static files and refusals ---------------------------------------------------
    def _process_request(self, connection: ServerConnection, request: Request) -> Optional[Response]:
        path = request.path
        is_ws = path.split('?', 1)[0] == '/ws'
        refusal = check_request(path, request.headers, self.token, self.host, websocket=is_ws)
        if refusal:
            self.refused_requests += 1
            status, reason = refusal
            self.log(f'refused {path.split("?", 1)[0]} from {connection.remote_address}: {status} {reason}')
            resp = connection.respond(status, reason + '\n')
            if status == 401:
                resp.headers['WWW-Authenticate'] = 'Bearer realm="kite console"'
            return resp
        if is_ws:
            return None   # go on with the WebSocket handshake
        found = lookup(self.files, path)
        if found is None:
            return connection.respond(404, 'not found\n')
        body, ctype = found
        headers = Headers([('Content-Type', ctype), ('Content-Length', str(len(body))),
                           ('Cache-Control', 'no-cache'), ('X-Content-Type-Options', 'nosniff'),
                           ('Content-Security-Policy', "default-src 'self'; connect-src 'self' ws: wss:; "
                                                       "style-src 'self' 'unsafe-inline'; img-src 'self' data:"),
                           ('X-Frame-Options', 'DENY')])
        if self.token and presented_token(path, request.headers) == self.token and '?' in path:
            headers['Set-Cookie'] = f'{COOKIE}={self.token}; HttpOnly; SameSite=Strict; Path=/'
        return Response(200, 'OK', headers, body)

    # --- WebSocket -------------------------------------------------------------------------
    async def _handler(self, ws: ServerConnection) -> None:
        origin = origin_of(ws)
        self.log(f'page connected: {origin}')
        self.clients.add(ws)
        bucket = TokenBucket(self.command_rate_hz, burst=10)
        try:
            await ws.send(to_json(self.backend.hello()))
            async for text in ws:
                if isinstance(text, str) and text.startswith('{"ack":'):
                    self._on_ack(ws, text)
                    continue
                cmd, reason = parse_command(text)
                if cmd is None:
                    self.backend.refused(None, origin, reason)
                    await ws.send(to_json(result_frame(None, Outcome(False, reason))))
                    continue
                if cmd.cmd != 'estop' and not bucket.allow(time.monotonic()):
                    reason = f'too many commands: at most {self.command_rate_hz:g} per second'
                    self.backend.refused(cmd, origin, reason)
                    await ws.send(to_json(result_frame(cmd, Outcome(False, reason))))
                    continue
                asyncio.create_task(self._execute(ws, cmd, origin))
        except ConnectionClosed:
            pass
        finally:
            self.clients.discard(ws)
            self.acked.pop(ws, None)
            self.log(f'page disconnected: {origin}')

    def _on_ack(self, ws: ServerConnection, text: str) -> None:
        try:
            seq = json.loads(text)['ack']
        except (ValueError, KeyError, TypeError):
            return
        if isinstance(seq, int):
            self.acked[ws] = max(seq, self.acked.get(ws, 0))

    def _may_send(self, ws: ServerConnection) -> bool:
        acked = self.acked.get(ws)
        return acked is None or self.seq - acked < MAX_IN_FLIGHT

    async def _execute(self, ws: ServerConnection, cmd, origin: str) -> None:
        try:
            future = self.backend.submit(cmd, origin)
            outcome = await asyncio.wait_for(asyncio.wrap_future(future), COMMAND_TIMEOUT_S)
        except asyncio.TimeoutError:
            outcome = Outcome(False, f'no answer within {COMMAND_TIMEOUT_S:g} s')
        except Exception as exc:  # a failing command must not take the server down
            outcome = Outcome(False, f'command failed: {exc!r}')
        try:
            await ws.send(to_json(result_frame(cmd, outcome)))
        except ConnectionClosed:
            pass

    async def _tick(self) -> None:
        try:
            await self._tick_loop()
        except asyncio.CancelledError:
            raise
        except Exception as exc:   # never silently: the page would freeze on its last frame
            self.error = f'frame ticker stopped: {exc!r}'
            self.log(self.error)

    async def _tick_loop(self) -> None:
        next_t = time.monotonic()
        while True:
            next_t += self.period_s
            ready = [c for c in self.clients if self._may_send(c)]
            self.frames_skipped += len(self.clients) - len(ready)
            if ready:
                try:
                    self.seq += 1
                    text = to_json({**self.backend.frame(), 'seq': self.seq})
                except Exception as exc:  # keep ticking; report once per failure
                    self.log(f'frame failed: {exc!r}')
                    text = None
                if text:
                    broadcast(ready, text)
                    self.frames_sent += 1
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))
            if time.monotonic() - next_t > 1.0:   # fell far behind (suspended laptop): resync
                next_t = time.monotonic()
