"""The frame watchdog: a thread of its own, independent of the executor (plain Python, threading).

The command watchdog and the servo frames are executor timers: if the executor stalls or a Phidget call
hangs inside a frame, neither runs and the servo board keeps the last pulse. This thread looks at when
the last frame was written; when none was for `timeout_s` it calls on_stall(gap_s) once (the core writes
neutral without waiting for the hung writer), and again only after frames have resumed.
"""
from __future__ import annotations

import threading
import time
from typing import Callable, Optional


class FrameWatchdog:
    def __init__(self, timeout_s: float, on_stall: Callable[[float], None],
                 clock: Callable[[], float] = time.monotonic):
        self.timeout_s = timeout_s
        self.on_stall, self.clock = on_stall, clock
        self.last_write: Optional[float] = None
        self.stalls = 0
        self._fired = False
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None

    @property
    def period_s(self) -> float:
        return min(0.01, self.timeout_s / 5.0)

    def kick(self, t: Optional[float] = None) -> None:
        """A frame was written."""
        self.last_write = self.clock() if t is None else t
        self._fired = False

    def check(self) -> Optional[float]:
        """One look (the thread's, or a test's): the gap if it fired now."""
        last = self.last_write
        if last is None or self._fired:
            return None
        gap = self.clock() - last
        if gap <= self.timeout_s:
            return None
        self._fired = True
        self.stalls += 1
        self.on_stall(gap)
        return gap

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self.last_write = self.clock()
        self._thread = threading.Thread(target=self._run, name='frame-watchdog', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            try:
                self.check()
            except Exception:  # the watchdog must outlive any error of what it calls
                pass

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=1.0)
        self._thread = None
        self.last_write = None
