"""/winch_driver/jog, served by a node and executor of their own on a thread of their own.

A jog runs for up to ~11 s through the driver's servo frames, which the driver's (single-threaded) executor
runs; its answer can only be given once it ends. The service's callback therefore waits here, on another
executor, while the driver's executor goes on with the frames and the readings that make up the jog.
(An `async` callback awaiting the jog stalled the driver's executor with this rclpy: its timers stopped.)
"""
from __future__ import annotations

import threading
from typing import Callable, Optional

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from kite_interfaces.srv import Jog
from kite_winch_driver.jog import LEAD_S, RUNOUT_S, JogRequest, JogResult

FIELDS = ('encoder_change_counts', 'readings', 'main_current_mean_a', 'storage_current_mean_a',
          'battery_voltage_mean_v', 'main_ratio_mean', 'main_ratio_std', 'storage_ratio_mean', 'storage_ratio_std',
          'battery_sensor_mean_v', 'battery_sensor_std_v', 'drift_main_ratio', 'drift_storage_ratio',
          'drift_battery_sensor_v')


class JogServer:
    def __init__(self, driver: Node, service: str, core_of: Callable[[], Optional[object]]):
        self.driver, self.core_of = driver, core_of
        # not the process's arguments: kite up's `-r __node:=winch_driver` would give it the driver's name
        self.node = Node(driver.get_name() + '_jog', context=driver.context, use_global_arguments=False,
                         enable_rosout=False)
        self.node.create_service(Jog, service, self._on_jog)
        self.executor = SingleThreadedExecutor(context=driver.context)
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, name='jog-service', daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running and self.driver.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.1)
            except Exception:  # the context went down under us (shutdown)
                return

    def _on_jog(self, req: Jog.Request, res: Jog.Response) -> Jog.Response:
        core, log = self.core_of(), self.driver.get_logger()
        if core is None:
            res.success, res.message = False, 'jog refused: the driver is not configured (no devices open)'
            return res
        request = JogRequest(req.main_voltage_v, req.storage_voltage_v, req.duration_s, req.check_polarity,
                             req.origin or 'unknown')
        box, done = [], threading.Event()
        why = core.start_jog(request, lambda result: (box.append(result), done.set()))
        if why:
            log.warning(f'jog from {request.origin}: {why}')
            res.success, res.message = False, why
            return res
        if not done.wait(LEAD_S + request.duration_s + RUNOUT_S + 5.0):
            core.end_jog('jog aborted: it did not end in time (servo frames stopped?)')
            done.wait(1.0)
        result: JogResult = box[0] if box else JogResult(False, 'jog aborted: no answer from the driver core')
        res.success, res.message = bool(result.success), result.message
        for name in FIELDS:
            setattr(res, name, type(getattr(res, name))(getattr(result, name)))
        if result.success:   # rclpy fixes a severity per call site: one call per level
            log.info(f'jog from {request.origin}: {result.message}')
        else:
            log.warning(f'jog from {request.origin}: {result.message}')
        return res

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=1.0)
        self.executor.remove_node(self.node)
        self.node.destroy_node()
