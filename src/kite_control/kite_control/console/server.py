"""The console's web server: static page and one WebSocket (/ws), in an asyncio thread (no rclpy).

It talks to the ROS side only through a backend object:
  backend.hello() -> dict            first frame to a new page (parameters, replay flag, ...)
  backend.frame() -> dict            the live frame, sent to every page when new data is there (notify()),
                                     at most at the frame rate and at least every KEEPALIVE_PERIODS periods
  backend.submit(Command, origin) -> concurrent.futures.Future[Outcome]
  backend.refused(Command|None, origin, reason)   log + publish a command refused before it went out
  backend.precheck(Command) -> str|None   why a command may not go out now (replay, checklist), or None
  backend.controller_mode() -> int|None   the controller's mode now (confirm.prompt_for)
The dangerous commands are confirmed here (console/confirm.py), commands are rate-limited per client
address, open pages are capped and wrong tokens throttled (ratelimit.py, auth.py).
"""
from __future__ import annotations

import asyncio
import json
import math
import threading
import time
from typing import Callable, Dict, Optional, Set
from urllib.parse import parse_qsl, urlencode, urlsplit

from websockets.asyncio.server import ServerConnection, broadcast, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from kite_control.console.auth import COOKIE, FailedAttempts, check_request
from kite_control.console.commands import Outcome, parse_command, result_frame
from kite_control.console.confirm import CONFIRM_TTL_S, NonceBook, gate
from kite_control.console.ratelimit import ClientBuckets, ConnectionCap, TokenBucket, frame_period_s
from kite_control.console.static import load_static, lookup

COMMAND_TIMEOUT_S = 5.0
MAX_IN_FLIGHT = 2
# with no new data a frame still goes this many periods after the last (the ages on the page keep counting);
# above 2, a 10 Hz stream at a 20 Hz frame rate never waits for a keep-alive frame just sent
KEEPALIVE_PERIODS = 3
# the frame rate is a token bucket: a stream as fast as the frame rate is not held back by its jitter, and the
# long-run rate stays the frame rate
FRAME_BURST = 1.5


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


def client_of(connection: ServerConnection) -> str:
    """The client's address: what the rate limit, the page cap and the token throttle count by."""
    addr = connection.remote_address
    return str(addr[0]) if addr else '?'


def without_token(path: str) -> str:
    """The same URL without its token, where the page is sent once the token is a cookie."""
    parts = urlsplit(path)
    query = urlencode([(k, v) for k, v in parse_qsl(parts.query, keep_blank_values=True) if k != 'token'])
    return parts.path + ('?' + query if query else '')


def origin_of(connection: ServerConnection) -> str:
    addr = connection.remote_address
    return f'console {addr[0]}:{addr[1]}' if addr else 'console'


class ConsoleServer:
    def __init__(self, backend, host: str, port: int, token: str = '', rate_hz: float = 20.0,
                 static_root: Optional[str] = None, log: Callable[[str], None] = print,
                 command_rate_hz: float = 5.0, confirm_ttl_s: float = CONFIRM_TTL_S,
                 keepalive_s: Optional[float] = None):
        self.backend = backend
        self.host, self.port, self.token = host, int(port), token
        self.period_s = frame_period_s(rate_hz)
        self.keepalive_s = KEEPALIVE_PERIODS * self.period_s if keepalive_s is None else keepalive_s
        self.files = load_static(static_root) if static_root else load_static()
        self.log = log
        self.command_rate_hz = command_rate_hz
        self.limits = ClientBuckets(command_rate_hz, burst=10)
        self.cap = ConnectionCap()
        self.fails = FailedAttempts()
        self.confirms = NonceBook(confirm_ttl_s)
        self.clients: Set[ServerConnection] = set()
        # flow control: a page MAX_IN_FLIGHT frames behind its acks skips frames, not queues them (docs/console.md)
        self.acked: Dict[ServerConnection, int] = {}
        self.seq = 0
        self.frames_sent = 0
        self.frames_skipped = 0
        self.refused_requests = 0
        self.throttled_requests = 0
        self.error: Optional[str] = None
        self._loop: Optional[asyncio.AbstractEventLoop] = None
        self._stop: Optional[asyncio.Event] = None
        self._fresh: Optional[asyncio.Event] = None
        self._fresh_pending = False   # one wake-up of the loop per frame, however fast the data comes
        self._owed = False            # a page behind its acks was skipped: a frame is due when it acks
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

    def notify(self) -> None:
        """New data for the pages (from any thread): the next frame goes as soon as the frame rate allows."""
        loop = self._loop
        if self._fresh_pending or loop is None or self._fresh is None:
            return
        self._fresh_pending = True
        try:
            loop.call_soon_threadsafe(self._fresh.set)
        except RuntimeError:   # the loop closed: the server is stopping
            pass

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
        self._fresh = asyncio.Event()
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
        refusal = self._refusal(client_of(connection), path, request.headers, is_ws)
        if refusal:
            status, reason = refusal
            self.log(f'refused {path.split("?", 1)[0]} from {connection.remote_address}: {status} {reason}')
            resp = connection.respond(status, reason + '\n')
            if status == 401:
                resp.headers['WWW-Authenticate'] = 'Bearer realm="kite console"'
            return resp
        if is_ws:
            return None   # go on with the WebSocket handshake
        if self.token and any(k == 'token' for k, _v in parse_qsl(urlsplit(path).query)):
            # the token leaves the URL (history, Referer, screenshots) for an HttpOnly cookie
            headers = Headers([('Location', without_token(path)), ('Cache-Control', 'no-store'),
                               ('Content-Length', '0'), ('Referrer-Policy', 'no-referrer'),
                               ('Set-Cookie', f'{COOKIE}={self.token}; HttpOnly; SameSite=Strict; Path=/')])
            return Response(303, 'See Other', headers, b'')
        found = lookup(self.files, path)
        if found is None:
            return connection.respond(404, 'not found\n')
        body, ctype = found
        headers = Headers([('Content-Type', ctype), ('Content-Length', str(len(body))),
                           ('Cache-Control', 'no-cache'), ('X-Content-Type-Options', 'nosniff'),
                           ('Content-Security-Policy', "default-src 'self'; connect-src 'self' ws: wss:; "
                                                       "style-src 'self' 'unsafe-inline'; img-src 'self' data:"),
                           ('X-Frame-Options', 'DENY'), ('Referrer-Policy', 'no-referrer')])
        return Response(200, 'OK', headers, body)

    def _refusal(self, client: str, path: str, headers, is_ws: bool):
        """(status, reason) for a request that may not proceed, else None; counts wrong tokens per client."""
        now = time.monotonic()
        wait = self.fails.locked(client, now)
        if wait is not None:
            self.throttled_requests += 1
            return 429, f'too many wrong tokens from {client}: wait {wait:.0f} s'
        refusal = check_request(path, headers, self.token, self.host, websocket=is_ws)
        if refusal and refusal[1] == 'wrong console token':
            self.fails.failed(client, now)
        elif self.token and refusal is None:
            self.fails.succeeded(client)
        if refusal is None and is_ws:
            why = self.cap.refusal(client)
            refusal = (503, why) if why else None
        if refusal:
            self.refused_requests += 1
        return refusal

    # --- WebSocket -------------------------------------------------------------------------
    async def _handler(self, ws: ServerConnection) -> None:
        origin, client = origin_of(ws), client_of(ws)
        too_many = self.cap.refusal(client)   # handshakes in flight together may pass _process_request
        if too_many:
            await ws.close(1013, too_many)
            return
        self.cap.opened(client)
        self.log(f'page connected: {origin}')
        self.clients.add(ws)
        try:
            await ws.send(to_json(self.backend.hello()))
            self._fresh.set()   # a new page gets its first frame at once
            async for text in ws:
                if isinstance(text, str) and text.startswith('{"ack":'):
                    self._on_ack(ws, text)
                    continue
                await self._on_command(ws, text, origin, client)
        except ConnectionClosed:
            pass
        finally:
            self.clients.discard(ws)
            self.acked.pop(ws, None)
            self.confirms.forget(ws)
            self.cap.closed(client)
            self.log(f'page disconnected: {origin}')

    async def _on_command(self, ws: ServerConnection, text, origin: str, client: str) -> None:
        """Parse, limit (per client), check and confirm one command, then run it; the E-STOP skips all but parsing."""
        cmd, reason = parse_command(text)
        if cmd is None:
            self.backend.refused(None, origin, reason)
            await ws.send(to_json(result_frame(None, Outcome(False, reason))))
            return
        if cmd.cmd != 'estop':
            refusal = self._check(ws, cmd, client)
            if refusal is not None:
                self.backend.refused(cmd, origin, refusal.message)
                await ws.send(to_json(result_frame(cmd, refusal)))
                return
        asyncio.create_task(self._execute(ws, cmd, origin))

    def _check(self, ws: ServerConnection, cmd, client: str) -> Optional[Outcome]:
        now = time.monotonic()
        if not self.limits.allow(client, now):
            return Outcome(False, f'too many commands: at most {self.command_rate_hz:g} per second from {client}')
        why_not = self.backend.precheck(cmd)
        if why_not:
            return Outcome(False, why_not)
        return gate(self.confirms, ws, cmd, self.backend.controller_mode(), now)

    def _on_ack(self, ws: ServerConnection, text: str) -> None:
        try:
            seq = json.loads(text)['ack']
        except (ValueError, KeyError, TypeError):
            return
        if isinstance(seq, int):
            self.acked[ws] = max(seq, self.acked.get(ws, 0))
            if self._owed and self._may_send(ws):   # it missed data while behind: the latest goes now
                self._owed = False
                self._fresh.set()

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
        last, frames = -math.inf, TokenBucket(1.0 / self.period_s, FRAME_BURST)
        while True:
            wait = frames.wait_s(time.monotonic())
            if wait > 0:
                await asyncio.sleep(wait)
            if not self._fresh.is_set():
                try:
                    await asyncio.wait_for(self._fresh.wait(), max(0.0, last + self.keepalive_s - time.monotonic()))
                except asyncio.TimeoutError:
                    pass
            self._fresh_pending = False
            self._fresh.clear()
            last = time.monotonic()
            sent, self._owed = self._send_frame()
            if sent or not self.clients:   # no page open: still no more wake-ups than the frame rate
                frames.allow(last)

    def _send_frame(self):
        """The frame to every page not too far behind its acks -> (sent, a page was skipped)."""
        ready = [c for c in self.clients if self._may_send(c)]
        skipped = len(self.clients) - len(ready)
        self.frames_skipped += skipped
        if not ready:
            return False, skipped > 0
        try:
            self.seq += 1
            text = to_json({**self.backend.frame(), 'seq': self.seq})
        except Exception as exc:  # keep ticking; report once per failure
            self.log(f'frame failed: {exc!r}')
            return False, skipped > 0
        broadcast(ready, text)
        self.frames_sent += 1
        return True, skipped > 0
