"""The bridge's core: connection, framing, dispatch, link state and the streams it sends (plain Python).

A node creates a Bridge, calls start() (its own I/O thread: the ROS executor never blocks on the link),
feeds set-points and winch state in, and receives `on_output(names)` calls from the I/O thread when
'imu', 'fix', 'state' or 'link' changed.

Only the configured autopilot is believed: a decoded message from any other system or component is
dropped and counted (sources.py) before a handler sees it, and with a signing key (signing_key_file)
every frame must carry a valid MAVLink 2 signature (framing.py, signing.py). A UDP link answers only
the address the autopilot's accepted frames came from.
"""
from __future__ import annotations

import os
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

from kite_control.mavlink import mavlink
from kite_control.mavlink.counters import FloodMeter
from kite_control.mavlink.dispatch import BridgeContext, Dispatcher
from kite_control.mavlink.framing import FrameParser
from kite_control.mavlink.link import Connection, LinkMonitor, exposure
from kite_control.mavlink.release import ReleaseProcedure, ReleaseResult
from kite_control.mavlink.setpoint import SetpointStreamer, attitude_target
from kite_control.mavlink.signing import SignatureCheck, load_key
from kite_control.mavlink.sources import SourceFilter
from kite_control.mavlink.spoiler import SpoilerSender, actuator_command
from kite_control.mavlink.winch_status import WinchSnapshot, WinchStatusSender, winch_status_message


@dataclass
class BridgeSettings:
    fcu_url: str = 'udpin:127.0.0.1:14550'   # this machine only, unless told otherwise
    fcu_baud: int = 57600
    system_id: int = 255
    component_id: int = 190
    target_system: int = 1
    target_component: int = 1
    heartbeat_timeout_s: float = 3.0
    heartbeat_rate_hz: float = 1.0
    setpoint_rate_hz: float = 10.0
    setpoint_stale_s: float = 1.0
    spoiler_actuator: int = 1          # DO_SET_ACTUATOR index (1-6) of the glider's spoiler
    winch_status_rate_hz: float = 2.0
    max_publish_rate_hz: float = 100.0
    flood_threshold_per_s: float = 2000.0
    reconnect_interval_s: float = 1.0
    signing_key_file: str = ''          # MAVLink 2 signing: sign all, accept only signed frames ('' = off)
    signing_link_id: int = 0


def _signing(settings: BridgeSettings):
    """(key or None, refusal: why the link must not open, warning)"""
    if not settings.signing_key_file:
        return None, '', ''
    try:
        key, warning = load_key(settings.signing_key_file)
    except ValueError as exc:  # never fall back to unsigned: no link at all, and say why
        return None, f'{exc}: signing requested, so the link stays closed', ''
    return key, '', warning


class Bridge:
    def __init__(self, settings: BridgeSettings, on_output: Callable[[set], None] = lambda names: None,
                 on_error: Callable[[str], None] = lambda text: None, clock: Callable[[], float] = time.monotonic):
        self.settings = s = settings
        self.clock = clock
        self._start_s = clock()
        self.on_output, self.on_error = on_output, on_error
        key, refusal, self.signing_warning = _signing(s)
        self.conn = Connection(s.fcu_url, s.fcu_baud, s.system_id, s.component_id, s.reconnect_interval_s, clock,
                               signing_key=key, signing_link_id=s.signing_link_id)
        if refusal:
            self.conn.config_error = self.conn.error = refusal
        self.exposure = exposure(s.fcu_url)
        self.ctx = BridgeContext(target_system=s.target_system, target_component=s.target_component,
                                 own_system=s.system_id, own_component=s.component_id,
                                 link=LinkMonitor(s.heartbeat_timeout_s))
        self.signature = SignatureCheck(key) if key is not None else None
        self.parser = FrameParser(self.ctx.counters, self.signature)
        self.sources = SourceFilter(self.ctx.counters, s.target_system, s.target_component)
        self.dispatcher = Dispatcher(max_rate_hz=s.max_publish_rate_hz)
        self.flood = FloodMeter(self.ctx.counters, s.flood_threshold_per_s)
        self.setpoint = SetpointStreamer(s.setpoint_rate_hz, s.setpoint_stale_s)
        self.spoiler = SpoilerSender()
        self.winch = WinchStatusSender(s.winch_status_rate_hz)
        self.releaser = ReleaseProcedure(self.conn.send, self.ctx.acks, s.target_system, s.target_component)
        self._hb_period_s = 1.0 / s.heartbeat_rate_hz
        self._next_hb_s = 0.0
        self._opens_seen = 0
        self._lock = threading.Lock()  # set-point and winch inputs from the ROS threads
        self._wake_r, self._wake_w = os.pipe()  # a new set-point wakes the I/O loop at once
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._wake_fds = (self._wake_r, self._wake_w)
        self._thread: Optional[threading.Thread] = None
        self._running = False
        self.last_error = ''

    # --- inputs from the ROS side (any thread)
    def set_pitch(self, pitch_rad: float, spoiler: Optional[float] = None) -> Optional[str]:
        with self._lock:
            refusal = self.setpoint.update(pitch_rad, self.clock())
            if refusal is None and spoiler is not None:
                refusal = self.spoiler.update(spoiler)
        if refusal is None and self._wake_fds:
            try:
                os.write(self._wake_w, b'!')
            except (BlockingIOError, OSError):
                pass  # already awake, or closed
        return refusal

    def set_winch(self, snapshot: WinchSnapshot) -> None:
        with self._lock:
            self.winch.update(snapshot, self.clock())

    def release(self, servo: int, pulse_us: int, timeout_s: float, retries: int) -> ReleaseResult:
        if not self.conn.is_open:
            return ReleaseResult(False, 255, 0, f'refused: no connection ({self.conn.error or "not open"})')
        return self.releaser.run(servo, pulse_us, timeout_s, retries)

    # --- the I/O loop
    def step(self, timeout_s: float = 0.01) -> None:
        """Read what arrives within timeout_s, dispatch it, send what is due, check the link."""
        for data, end, sender in self.conn.read(timeout_s, self._wake_r):
            now = self.clock()
            msgs = self.parser.feed(data, end_of_packet=end)
            if msgs:
                self.flood.tick(now, len(msgs))
            accepted = [m for m in msgs if self.sources.accept(m)]
            if accepted:
                self.conn.accept_peer(sender)  # UDP: from now on the answers go where the autopilot is
            changed = set()
            for msg in accepted:
                changed |= self.dispatcher.dispatch(msg, self.ctx, now)
            if changed:
                self._emit(changed)
        if self.conn.opens != self._opens_seen:
            if self._opens_seen:
                self.ctx.counters.reconnects += 1
            self._opens_seen = self.conn.opens
        now = self.clock()
        self._send_due(now)
        if self.ctx.link.check(now):
            self._emit({'link'})
        if self.conn.error and self.conn.error != self.last_error:
            self.on_error(self.conn.error)
        self.last_error = self.conn.error

    def _send_due(self, now: float) -> None:
        if not self.conn.is_open:
            return
        if now >= self._next_hb_s:
            self._next_hb_s = max(self._next_hb_s + self._hb_period_s, now)
            self.conn.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                                             0, 0, mavlink.MAV_STATE_ACTIVE, 3))
        with self._lock:
            pitch = self.setpoint.due(now)
            # the spoiler goes with a live pitch stream only: a silent controller's last value is not held
            spoiler = self.spoiler.due(now) if self.setpoint.active(now) else None
            winch = self.winch.due(now)
        boot_ms = int((now - self._start_s) * 1000)
        if pitch is not None:
            with self.ctx.lock:
                yaw = self.ctx.glider.yaw_rad
                self.ctx.glider.pitch_setpoint_rad = pitch
            self.conn.send(attitude_target(pitch, yaw if yaw == yaw else 0.0, boot_ms,
                                           self.settings.target_system, self.settings.target_component))
        if spoiler is not None:
            self.conn.send(actuator_command(spoiler, self.settings.spoiler_actuator, self.settings.target_system,
                                            self.settings.target_component))
        if winch is not None:
            self.conn.send(winch_status_message(winch, int((now - self._start_s) * 1e6)))

    def _emit(self, names: set) -> None:
        try:
            self.on_output(names)
        except Exception as exc:  # noqa: BLE001 - a publishing error is reported, the loop goes on
            self.on_error(f'output {sorted(names)}: {type(exc).__name__}: {exc}')

    def start(self) -> None:
        self._running = True
        self._thread = threading.Thread(target=self._run, name='mavlink-io', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while self._running:
            try:
                self.step(0.01)
            except Exception as exc:  # noqa: BLE001 - the reader must outlive any surprise
                self.on_error(f'I/O loop: {type(exc).__name__}: {exc}')
                time.sleep(0.05)

    def stop(self) -> None:
        self._running = False
        if self._thread is not None:
            self._thread.join(2.0)
        self.conn.close()
        fds, self._wake_fds = self._wake_fds, ()
        for fd in fds:  # once only: a closed fd number may be reused by someone else
            os.close(fd)

    def status(self) -> dict:
        now = self.clock()
        c = self.ctx.counters
        return dict(c.as_dict(), connected=self.ctx.link.connected,
                    last_heartbeat_age_s=round(self.ctx.link.age(now), 3), link_losses=self.ctx.link.losses,
                    connection_open=self.conn.is_open, connection_error=self.conn.error,
                    setpoint_streaming=self.setpoint.active(now), setpoints_sent=self.setpoint.sent,
                    setpoints_refused=self.setpoint.refused, winch_status_sent=self.winch.sent,
                    handler_errors=self.dispatcher.handler_errors, rejected_values=self.ctx.rejections,
                    last_rejection=self.ctx.last_rejection, message_rate_per_s=round(self.flood.last_rate_per_s, 1),
                    foreign_sources=self.sources.summary(), last_foreign=self.sources.last_foreign,
                    acks_for_others=self.ctx.acks_for_others,
                    signing='on' if self.signature else 'off', peer=self.conn.peer,
                    exposure=self.exposure + ('' if self.signature or not self.exposure else
                                              ', unsigned: any machine there can talk to the bridge'))
