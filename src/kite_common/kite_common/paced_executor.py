"""A single-threaded executor that pauses before each wait: for a node whose callbacks drain their
queues (the recorder), one wake-up then takes everything that arrived during the pause, instead of one
wake-up per message. A wake-up (the wait set built and waited on) costs far more than taking a message.

The pause is the largest `wake_pause_s` attribute of the executor's nodes (0 or none: rclpy's behaviour)."""
from __future__ import annotations

import time

from rclpy.executors import SingleThreadedExecutor


class PacedExecutor(SingleThreadedExecutor):
    def pause_s(self) -> float:
        return max((float(getattr(n, 'wake_pause_s', 0.0)) for n in self.get_nodes()), default=0.0)

    def _wait_for_ready_callbacks(self, *args, **kwargs):
        # rclpy asks for a new generator only once every callback the last wait found has run
        pause = self.pause_s()
        if pause > 0:
            time.sleep(pause)
        yield from super()._wait_for_ready_callbacks(*args, **kwargs)
